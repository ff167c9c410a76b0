/* tests/test_eval.c — the experiments' metrics and baselines on analytic cases: centred and split
 * MSE, distortion of a scaled and a rotated mesh, linear interpolation endpoints, ARAP returning X
 * for handles at rest and reproducing a rigid motion, the localized-ARAP handle rule, the
 * variants' identity at initialisation, and a tiny end-to-end `pandas experiment` (with reuse). */
#include "test_util.h"

#include "core/fileio.h"
#include "geom/arap.h"
#include "geom/operators.h"
#include "geom/primitives.h"
#include "model/metrics.h"
#include "model/model.h"
#include "model/model_io.h"
#include "train/baselines.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

PN_TEST(eval, mse_centred_and_split) {
    double A[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, B[12];
    for (int i = 0; i < 12; i++) B[i] = A[i] + (i % 3 == 0 ? 0.5 : 0);   /* shift x by 0.5 */
    double raw = pn_mse_vertex(A, B, 4, 0), cen = pn_mse_vertex(A, B, 4, 1), want = 0.25, zero = 0;
    check_close(t, "uncentred MSE of a shift", &raw, &want, 1, 1e-14, 0);
    check_close(t, "centred MSE of a shift", &cen, &zero, 1, 0, 1e-15);
    B[3] += 1.0;   /* vertex 1 moved by a further 1 in x: squared error 1.5^2 */
    uint8_t sel[4] = {0, 1, 0, 0};
    double in, out, win = 2.25, wout = 0.25;
    pn_mse_vertex_split(A, B, 4, sel, &in, &out);
    check_close(t, "MSE inside the selection", &in, &win, 1, 1e-14, 0);
    check_close(t, "MSE outside the selection", &out, &wout, 1, 1e-14, 0);
}

PN_TEST(eval, distortion_of_scale_and_rotation) {
    pn_mesh X;
    CHECK_OK(t, pn_icosphere(&X, 2, 1.0));
    double *A = pn_malloc_array((size_t)X.nv * 3, sizeof *A);
    const double s = 1.3;
    for (long k = 0; k < 3L * X.nv; k++) A[k] = s * X.V[k];
    pn_distortion d = pn_mesh_distortion(A, X.V, X.F, X.nf, NULL);
    double got[3] = {d.edge, d.area, d.normal_deg}, want[3] = {s - 1, s * s - 1, 0};
    check_close(t, "scaled copy: edge, area, normal", got, want, 3, 1e-12, 1e-6);
    const double th = 0.3;   /* rotation about z: lengths and areas kept, every normal turns */
    for (int v = 0; v < X.nv; v++) {
        const double *p = X.V + 3 * v;
        A[3 * v] = cos(th) * p[0] - sin(th) * p[1];
        A[3 * v + 1] = sin(th) * p[0] + cos(th) * p[1];
        A[3 * v + 2] = p[2];
    }
    d = pn_mesh_distortion(A, X.V, X.F, X.nf, NULL);
    /* the angle between n and R n for a rotation about z: cos a = nz^2 + (1 - nz^2) cos th */
    double wn = 0;
    for (int f = 0; f < X.nf; f++) {
        const double *a = X.V + 3 * X.F[3 * f], *b = X.V + 3 * X.F[3 * f + 1], *c = X.V + 3 * X.F[3 * f + 2];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
        double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), nz = n[2] / l;
        double ca = nz * nz + (1 - nz * nz) * cos(th);
        wn += acos(ca > 1 ? 1 : ca) * 180 / M_PI / X.nf;
    }
    double got2[3] = {d.edge, d.area, d.normal_deg}, want2[3] = {0, 0, wn};
    check_close(t, "rotated copy: edge, area, normal", got2, want2, 3, 1e-9, 1e-9);
    d = pn_mesh_distortion(X.V, X.V, X.F, X.nf, NULL);
    CHECK(t, d.edge == 0 && d.area == 0 && d.normal_deg < 1e-6, "distortion of X against X is 0");
    pn_free(A);
    pn_mesh_free(&X);
}

PN_TEST(eval, linear_interpolation_endpoints) {
    double A[6] = {0, 1, 2, 3, 4, 5}, B[6] = {5, 4, 3, 2, 1, 0}, V[6], mid[6];
    pn_baseline_linear(V, A, B, 2, 0.0);
    check_close(t, "t = 0 gives A", V, A, 6, 0, 0);
    pn_baseline_linear(V, A, B, 2, 1.0);
    check_close(t, "t = 1 gives B", V, B, 6, 0, 0);
    pn_baseline_linear(V, A, B, 2, 0.5);
    for (int i = 0; i < 6; i++) mid[i] = 2.5;
    check_close(t, "t = 1/2 gives the midpoint", V, mid, 6, 1e-15, 0);
}

static pn_status test_mesh(pn_mesh *m) { return pn_uv_ellipsoid(m, 16, 10, 1.0, 0.7, 0.5, 0.0); }

PN_TEST(eval, arap_handles_at_rest_return_x) {
    pn_mesh X;
    CHECK_OK(t, test_mesh(&X));
    uint8_t *con = pn_calloc((size_t)X.nv, 1);
    double *V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
    for (int v = 0; v < X.nv; v += 7) con[v] = 1;
    for (long k = 0; k < 3L * X.nv; k++) V[k] = 0;   /* any start */
    pn_arap_info info;
    CHECK_OK(t, pn_arap_deform(&X, con, X.V, NULL, V, &info));
    check_close(t, "ARAP with handles at rest", V, X.V, 3L * X.nv, 0, 1e-10);
    CHECK(t, info.energy < 1e-20, "energy %.3e at rest", info.energy);
    pn_free(con);
    pn_free(V);
    pn_mesh_free(&X);
}

PN_TEST(eval, arap_reproduces_rigid_motion) {
    pn_mesh X;
    CHECK_OK(t, test_mesh(&X));
    uint8_t *con = pn_calloc((size_t)X.nv, 1);
    double *V = pn_malloc_array((size_t)X.nv * 3, sizeof *V), *T = pn_malloc_array((size_t)X.nv * 3, sizeof *T);
    /* R = rotation by 0.6 rad about (1, 1, 0)/sqrt 2, then a translation */
    const double a = 0.6, u[3] = {M_SQRT1_2, M_SQRT1_2, 0}, tr[3] = {0.3, -0.2, 0.5};
    double R[9], c = cos(a), s = sin(a);
    const double K[9] = {0, -u[2], u[1], u[2], 0, -u[0], -u[1], u[0], 0};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double kk = 0;
            for (int q = 0; q < 3; q++) kk += K[3 * i + q] * K[3 * q + j];
            R[3 * i + j] = (i == j) + s * K[3 * i + j] + (1 - c) * kk;
        }
    for (int v = 0; v < X.nv; v++)
        for (int i = 0; i < 3; i++)
            T[3 * v + i] = R[3 * i] * X.V[3 * v] + R[3 * i + 1] * X.V[3 * v + 1] +
                           R[3 * i + 2] * X.V[3 * v + 2] + tr[i];
    for (int v = 0; v < X.nv; v++) con[v] = X.V[3 * v] > 0.6;   /* one cap constrained */
    pn_arap_opts o;
    pn_arap_opts_default(&o);
    o.max_iter = 300;
    o.tol = 1e-14;
    pn_arap_info info;
    CHECK_OK(t, pn_arap_deform(&X, con, T, &o, V, &info));
    check_close(t, "ARAP of a rigidly moved cap = the rigid motion", V, T, 3L * X.nv, 0, 1e-6);
    CHECK(t, info.iterations >= 1, "ran %d iterations", info.iterations);
    /* a component without a constrained vertex is refused */
    memset(con, 0, (size_t)X.nv);
    CHECK_FAILS(t, pn_arap_deform(&X, con, T, &o, V, NULL), PN_ERR_INVALID, "no constrained vertex");
    pn_free(con);
    pn_free(V);
    pn_free(T);
    pn_mesh_free(&X);
}

PN_TEST(eval, arap_partial_handle_rule) {
    pn_mesh X, Y;
    CHECK_OK(t, test_mesh(&X));
    CHECK_OK(t, test_mesh(&Y));
    double *m = pn_calloc((size_t)X.nf, sizeof *m), *V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
    int nin = 0;
    uint8_t *in = pn_calloc((size_t)X.nv, 1);
    for (int f = 0; f < X.nf; f++) {
        double x = 0;
        for (int k = 0; k < 3; k++) x += X.V[3 * X.F[3 * f + k]] / 3;
        if (x > 0.3) {
            m[f] = 1;
            for (int k = 0; k < 3; k++) in[X.F[3 * f + k]] = 1;
        }
    }
    for (int v = 0; v < X.nv; v++) nin += in[v];
    /* Y = X moved inside the mask only: the fixed part stays exactly at X */
    for (int v = 0; v < Y.nv; v++)
        if (in[v]) Y.V[3 * v + 1] += 0.2 * (X.V[3 * v] - 0.3);
    int nh = 0;
    CHECK_OK(t, pn_baseline_arap_partial(&X, &Y, m, V, &nh, NULL));
    CHECK(t, nh == (nin / 10 > 0 ? nin / 10 : 1), "handle = 10%% of %d masked vertices (got %d)", nin, nh);
    double err_out = 0, moved = 0;
    for (int v = 0; v < X.nv; v++)
        for (int k = 0; k < 3; k++) {
            if (!in[v]) err_out = fmax(err_out, fabs(V[3 * v + k] - X.V[3 * v + k]));
            else moved = fmax(moved, fabs(V[3 * v + k] - X.V[3 * v + k]));
        }
    CHECK(t, err_out == 0, "outside the mask stays at X (max move %.3e)", err_out);
    CHECK(t, moved > 0.01, "the masked part moves towards the handle (max %.3e)", moved);
    /* Y = X: ARAP returns X */
    CHECK_OK(t, pn_baseline_arap_partial(&X, &X, m, V, NULL, NULL));
    check_close(t, "localized ARAP towards X returns X", V, X.V, 3L * X.nv, 0, 1e-10);
    pn_free(m); pn_free(V); pn_free(in);
    pn_mesh_free(&X);
    pn_mesh_free(&Y);
}

/* An untrained model of every variant decodes X exactly (zero last layer). */
PN_TEST(eval, variants_untrained_return_x) {
    pn_mesh X;
    CHECK_OK(t, test_mesh(&X));
    pn_operators op;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 8;
    CHECK_OK(t, pn_operators_init(&op, &X, &oo));
    static const char *const what[3] = {"geometry: untrained decode",
                                        "displacements: untrained decode",
                                        "decoder DiffusionNet: untrained decode"};
    for (int variant = 0; variant < 3; variant++) {
        pn_model_config c = pn_model_config_default();
        c.width = 8; c.n_block = 1; c.k_eig = 8; c.latent = 8; c.spectral_s = 2;
        c.dec_width = 8; c.dec_layers = 2; c.dec_groups = 2; c.dropout = 0;
        if (variant == 0) c.features = PN_FEATURES_GEOMETRY;
        else if (variant == 1) { c.decoder = PN_DECODER_DISPLACEMENTS; c.normal_loss = 0; }
        else c.decoder = PN_DECODER_DIFFUSIONNET;
        pn_model M;
        CHECK_OK(t, pn_model_init(&M, &c, 2));
        pn_model_mesh mm;
        CHECK_OK(t, pn_model_mesh_init(&mm, &M, &X, &op));
        pn_model_ws ws = {0};
        pn_model_source src;
        CHECK_OK(t, pn_model_encode_source(&M, &ws, &mm, &src));
        pn_real *Z = pn_calloc((size_t)X.nf * 8, sizeof *Z);
        double *V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
        for (long k = 0; k < 8L * X.nf; k++) Z[k] = (pn_real)(0.1 * sin((double)k));
        CHECK_OK(t, pn_model_decode(&M, &ws, &mm, &src, Z, NULL, V, NULL));
        check_close(t, what[variant], V, X.V, 3L * X.nv, 0, 1e-9);
        pn_free(Z); pn_free(V);
        pn_model_source_free(&src);
        pn_model_ws_free(&ws);
        pn_model_mesh_free(&mm);
        pn_model_free(&M);
    }
    pn_model_config bad = pn_model_config_default();
    bad.decoder = PN_DECODER_DISPLACEMENTS;   /* the normal loss needs Jacobians */
    CHECK_FAILS(t, pn_model_config_check(&bad), PN_ERR_INVALID, "normal-loss 0");
    bad = pn_model_config_default();
    bad.features = PN_FEATURES_GEOMETRY;
    bad.latent = 4;
    CHECK_FAILS(t, pn_model_config_check(&bad), PN_ERR_INVALID, "latent >= 7");
    pn_operators_free(&op);
    pn_mesh_free(&X);
}

/* The decoder DiffusionNet survives a save / load: config.decoder = "diffusionnet" in the
 * metadata, the same tensors, and the loaded model decodes a code field (per-face codes, some
 * faces zero) to the same vertices and Jacobians as the saved one. */
PN_TEST(eval, diffusionnet_decoder_save_load_round_trip) {
    pn_mesh X;
    CHECK_OK(t, test_mesh(&X));
    pn_operators op;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 8;
    CHECK_OK(t, pn_operators_init(&op, &X, &oo));
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 8; c.latent = 8; c.spectral_s = 2;
    c.dec_width = 8; c.dec_layers = 2; c.dec_groups = 2; c.dropout = 0;
    c.decoder = PN_DECODER_DIFFUSIONNET;
    pn_model M, L;
    CHECK_OK(t, pn_model_init(&M, &c, 4));
    for (int i = 0; i < M.P.n; i++)   /* a non-trivial decoder (its last layer starts at zero) */
        if (strstr(M.P.t[i].name, "decoder.last_lin"))
            for (long k = 0; k < M.P.t[i].numel; k++)
                M.P.data[M.P.t[i].offset + k] = (pn_real)(0.05 * sin(1.3 * (double)k + i));
    const char *path = pn_test_tmp_path(t, "dec.safetensors");
    pn_ckpt_meta meta = {0};
    CHECK_OK(t, pn_model_config_to_meta(&c, &meta));
    CHECK_OK(t, pn_model_save(&M, path, &meta));
    pn_ckpt_meta_free(&meta);
    CHECK_OK(t, pn_model_load(&L, path, &meta));
    const char *v = pn_ckpt_meta_get(&meta, "config.decoder");
    CHECK(t, v && !strcmp(v, "diffusionnet"), "config.decoder = %s", v ? v : "(missing)");
    CHECK(t, L.cfg.decoder == PN_DECODER_DIFFUSIONNET && L.n_lin == 0, "loaded decoder %d, %d MLP "
          "layers", (int)L.cfg.decoder, L.n_lin);
    CHECK(t, L.P.total == M.P.total && !memcmp(L.P.data, M.P.data, (size_t)M.P.total *
                                                sizeof *M.P.data), "tensors differ after load");
    pn_ckpt_meta_free(&meta);
    double *V[2], *J[2];
    pn_real *Z = pn_calloc((size_t)X.nf * 8, sizeof *Z);
    for (long k = 0; k < 8L * X.nf; k++)
        if ((k / 8) % 3) Z[k] = (pn_real)(0.2 * sin((double)k));   /* every third face zero */
    for (int m = 0; m < 2; m++) {
        pn_model *P = m ? &L : &M;
        pn_model_mesh mm;
        CHECK_OK(t, pn_model_mesh_init(&mm, P, &X, &op));
        pn_model_ws ws = {0};
        pn_model_source src;
        CHECK_OK(t, pn_model_encode_source(P, &ws, &mm, &src));
        V[m] = pn_malloc_array((size_t)X.nv * 3, sizeof *V[m]);
        J[m] = pn_malloc_array((size_t)X.nf * 9, sizeof *J[m]);
        CHECK_OK(t, pn_model_decode(P, &ws, &mm, &src, Z, NULL, V[m], J[m]));
        pn_model_source_free(&src);
        pn_model_ws_free(&ws);
        pn_model_mesh_free(&mm);
    }
    double moved = 0;
    for (long k = 0; k < 3L * X.nv; k++) moved = fmax(moved, fabs(V[0][k] - X.V[k]));
    CHECK(t, moved > 1e-4, "the decoder moves X (max %.3e): the check is not vacuous", moved);
    check_close(t, "loaded model: same vertices", V[1], V[0], 3L * X.nv, 0, 0);
    check_close(t, "loaded model: same Jacobians", J[1], J[0], 9L * X.nf, 0, 0);
    for (int m = 0; m < 2; m++) { pn_free(V[m]); pn_free(J[m]); }
    pn_free(Z);
    pn_model_free(&M);
    pn_model_free(&L);
    pn_operators_free(&op);
    pn_mesh_free(&X);
}

static long file_mtime_ns(const char *p) {
    struct stat st;
    if (stat(p, &st) != 0) return -1;
    return (long)st.st_mtim.tv_sec * 1000000000L + st.st_mtim.tv_nsec;
}

PN_TEST(eval, experiment_end_to_end) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], line[6000], out[65536], p[1400];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    /* a tiny synthetic hand set: 3 subjects (train, val, test), one sequence, partial poses */
    snprintf(line, sizeof line, "cd '%s' && '%s' synth hand --out data --identities 3 --poses 4 "
             "--sequences 1 --frames 4 --vertices 300 --remeshed 0 --quiet", dir, getenv("PN_PANDAS"));
    CHECK(t, pn_test_run(t, line, out, sizeof out) == 0, "synth: %s", out);
    snprintf(line, sizeof line, "cd '%s' && '%s' experiment --data data --out rep --steps 2 "
             "--configs ours,global-code,displacements,decoder-diffusionnet --cache cache "
             "--threads 1", dir,
             getenv("PN_PANDAS"));
    CHECK(t, pn_test_run(t, line, out, sizeof out) == 0, "experiment: %s", out);
    snprintf(p, sizeof p, "%s/rep/report.md", dir);
    unsigned char *md = NULL;
    size_t n = 0;
    CHECK_OK(t, pn_read_file(p, 1 << 20, &md, &n));
    if (md) {
        const char *want[] = {"## Table 1", "## Tables 2–3", "## Partial deformation", "## Ablation",
                              "| identity | ", "| linear | ", "| arap | ", "| ours | ",
                              "| global-code | ", "| displacements | ",
                              "| decoder-diffusionnet | ", "2 steps"};
        for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
            CHECK(t, strstr((const char *)md, want[i]) != NULL, "report.md has '%s'", want[i]);
        /* the identity row of Table 1 is the reference: ratio exactly 1 */
        const char *id = strstr((const char *)md, "| identity | ");
        CHECK(t, id && strstr(id, "| 1.000 |") && strstr(id, "| 1.000 |") < strchr(id, '\n'),
              "identity ratio 1.000");
        /* at least one sequence and one partial pose were found and measured */
        CHECK(t, strstr((const char *)md, " 0 partial poses") == NULL, "partial poses found");
        CHECK(t, strstr((const char *)md, " 0 sequences") == NULL, "sequences found");
    }
    pn_free(md);
    snprintf(p, sizeof p, "%s/rep/report.json", dir);
    CHECK(t, file_mtime_ns(p) > 0, "report.json written");
    unsigned char *js = NULL;
    CHECK_OK(t, pn_read_file(p, 1 << 24, &js, &n));
    if (js) {   /* per-pose rows of every run, and no per-pose value missing for the model */
        const char *r = strstr((const char *)js, "\"ours\"");
        const char *q = r ? strstr(r, "\"recon_pose_mse\":") : NULL;
        CHECK(t, q != NULL, "report.json has the per-pose reconstruction rows of ours");
        if (q) {
            const char *end = strchr(q, ']'), *x = q;
            int nulls = 0;
            for (; end && x < end; x++) nulls += !strncmp(x, "null", 4);
            CHECK(t, end && nulls == 0 && strchr(q, ',') < end, "every test pose has a value");
        }
    }
    if (js) {   /* placed (not centred) errors: never below the centred ones (centring is the
                 * best translation), for the identity and for the model */
        cJSON *root = cJSON_Parse((const char *)js), *m;
        int checked = 0;
        const cJSON *methods = root ? cJSON_GetObjectItem(root, "methods") : NULL;
        cJSON_ArrayForEach(m, methods) {
            const cJSON *mean = cJSON_GetObjectItem(m, "mean");
            const cJSON *c = cJSON_GetObjectItem(mean, "recon_mse"),
                        *pl = cJSON_GetObjectItem(mean, "recon_mse_placed");
            if (!cJSON_IsNumber(c)) continue;
            CHECK(t, cJSON_IsNumber(pl) && pl->valuedouble >= c->valuedouble * (1 - 1e-12),
                  "%s: placed MSE %g, centred %g", cJSON_GetStringValue(cJSON_GetObjectItem(m, "name")),
                  cJSON_IsNumber(pl) ? pl->valuedouble : -1, c->valuedouble);
            checked++;
        }
        CHECK(t, checked >= 2, "placed errors of %d methods", checked);
        cJSON_Delete(root);
    }
    pn_free(js);
    snprintf(p, sizeof p, "%s/rep/figures/interp_error.png", dir);
    CHECK(t, file_mtime_ns(p) > 0, "interpolation figure written");
    snprintf(p, sizeof p, "%s/rep/figures/partial_heatmap.png", dir);
    CHECK(t, file_mtime_ns(p) > 0, "partial heat map written");
    /* a second run reuses the finished models (their files are not rewritten) */
    snprintf(line, sizeof line, "ls '%s'/rep/models/ours-seed0-*.safetensors", dir);
    CHECK(t, pn_test_run(t, line, out, sizeof out) == 0, "model file: %s", out);
    char model[1400];
    snprintf(model, sizeof model, "%.*s", (int)strcspn(out, "\n"), out);
    long before = file_mtime_ns(model);
    snprintf(line, sizeof line, "cd '%s' && '%s' experiment --data data --out rep --steps 2 "
             "--configs ours,global-code,displacements,decoder-diffusionnet --cache cache "
             "--threads 1 --no-figures", dir,
             getenv("PN_PANDAS"));
    CHECK(t, pn_test_run(t, line, out, sizeof out) == 0, "second experiment: %s", out);
    CHECK(t, before > 0 && file_mtime_ns(model) == before, "the second run reused %s", model);
    /* bad usage */
    snprintf(line, sizeof line, "cd '%s' && '%s' experiment --data data --out rep2 --configs ours",
             dir, getenv("PN_PANDAS"));
    CHECK(t, pn_test_run(t, line, out, sizeof out) == 2 && strstr(out, "budget"), "no budget: %s", out);
    snprintf(line, sizeof line, "cd '%s' && '%s' experiment --data data --out rep2 --steps 1 "
             "--configs ours,nope --cache cache", dir, getenv("PN_PANDAS"));
    CHECK(t, pn_test_run(t, line, out, sizeof out) == 1 && strstr(out, "unknown configuration 'nope'"),
          "unknown configuration: %s", out);
}
