/* tests/test_eval_placed.c — `pandas eval`'s placed errors (issue 26) on analytic cases: the
 * prediction placed as `deform` places it (X's centroid) against the true pose where it is.
 *
 * Data: one subject, X an ellipsoid away from the origin, targets X + t (a shift) and R X + t (R
 * the 90-degree turn about z).  An untrained model predicts X (J = I): centred error 0 on the
 * shift, placed error |t|^2, the identity's likewise.  A model whose decoder gives J = R on every
 * face predicts R X: centred error 0 on the turn, placed error |(I - R) mean X - t|^2 (the
 * turn moves the centroid, the placement puts it back at X's).  Both computed here from the
 * meshes as read back; placed - centred is the same for the model and the identity. */
#include "test_util.h"

#include "core/fileio.h"
#include "geom/primitives.h"
#include "model/model_io.h"
#include "train/evaluate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double R90[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
static const double SHIFT[3] = {0.25, -0.5, 0.125};

static void turn(const double *R, const double *p, double *q) {
    for (int i = 0; i < 3; i++) q[i] = R[3 * i] * p[0] + R[3 * i + 1] * p[1] + R[3 * i + 2] * p[2];
}

/* dir/templates/s01_rest.ply, dir/poses/s01_shift.ply, dir/poses/s01_turn.ply; X, Ys, Yt: the
 * meshes as read back (float32 coordinates). */
static void write_set(pn_test_ctx *t, const char *dir, pn_mesh *X, pn_mesh *Ys, pn_mesh *Yt) {
    char p[1200];
    pn_mesh A, B;
    CHECK_OK(t, pn_uv_ellipsoid(&A, 16, 10, 1.0, 0.7, 0.5, 0.0));
    for (int v = 0; v < A.nv; v++) A.V[3 * v] += 0.6, A.V[3 * v + 1] -= 0.3;
    snprintf(p, sizeof p, "%s/templates", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    snprintf(p, sizeof p, "%s/poses", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    snprintf(p, sizeof p, "%s/templates/s01_rest.ply", dir);
    CHECK_OK(t, pn_mesh_write(&A, p, NULL, NULL));
    CHECK_OK(t, pn_mesh_read(X, p));
    CHECK_OK(t, pn_mesh_copy(&B, X));
    for (int v = 0; v < B.nv; v++)
        for (int i = 0; i < 3; i++) B.V[3 * v + i] += SHIFT[i];
    snprintf(p, sizeof p, "%s/poses/s01_shift.ply", dir);
    CHECK_OK(t, pn_mesh_write(&B, p, NULL, NULL));
    CHECK_OK(t, pn_mesh_read(Ys, p));
    for (int v = 0; v < B.nv; v++) {
        turn(R90, X->V + 3 * v, B.V + 3 * v);
        for (int i = 0; i < 3; i++) B.V[3 * v + i] += SHIFT[i];
    }
    snprintf(p, sizeof p, "%s/poses/s01_turn.ply", dir);
    CHECK_OK(t, pn_mesh_write(&B, p, NULL, NULL));
    CHECK_OK(t, pn_mesh_read(Yt, p));
    pn_mesh_free(&A);
    pn_mesh_free(&B);
}

/* A small model: untrained (rigid = 0, J = I) or with J = R90 on every face (rigid = 1). */
static void small_model(pn_test_ctx *t, pn_model *M, int rigid) {
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 8; c.latent = 8; c.spectral_s = 2;
    c.dec_width = 8; c.dec_layers = 2; c.dec_groups = 2; c.dropout = 0;
    c.zero_exact = 0;
    CHECK_OK(t, pn_model_init(M, &c, 4));
    const int last = M->n_lin - 1;
    for (long i = 0; i < 9L * M->dims[last]; i++) M->P.data[M->dec_w[last] + i] = 0;
    for (int k = 0; rigid && k < 9; k++)
        M->P.data[M->dec_b[last] + k] = (pn_real)(R90[k] - (k % 4 == 0 ? 1.0 : 0.0));
}

/* (1/n) sum_v |P_v - Y_v|^2 with P = R X + (I - R) mean X (R NULL: P = X). */
static double placed_want(const pn_mesh *X, const pn_mesh *Y, const double *R) {
    double c[3] = {0, 0, 0}, e = 0;
    for (int v = 0; v < X->nv; v++)
        for (int i = 0; i < 3; i++) c[i] += X->V[3 * v + i] / X->nv;
    double Rc[3];
    if (R) turn(R, c, Rc);
    for (int v = 0; v < X->nv; v++) {
        double q[3];
        if (R) turn(R, X->V + 3 * v, q);
        for (int i = 0; i < 3; i++) {
            double pv = R ? q[i] + c[i] - Rc[i] : X->V[3 * v + i], d = pv - Y->V[3 * v + i];
            e += d * d;
        }
    }
    return e / X->nv;
}

static const pn_eval_row *row_named(const pn_eval_report *r, const char *name) {
    for (int i = 0; i < r->n; i++)
        if (!strcmp(r->rows[i].name, name)) return &r->rows[i];
    return NULL;
}

PN_TEST(eval, placed_errors_analytic) {
    char dir[1024];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X, Ys, Yt;
    write_set(t, dir, &X, &Ys, &Yt);
    for (int rigid = 0; rigid < 2; rigid++) {
        pn_model M;
        small_model(t, &M, rigid);
        pn_eval_options o;
        pn_eval_options_default(&o);
        o.data_dir = dir;
        o.split = PN_SPLIT_ALL;
        o.cache_dir = "";
        pn_eval_report r;
        CHECK_OK(t, pn_evaluate(&M, &o, &r));
        const pn_eval_row *s = row_named(&r, "s01_shift"), *u = row_named(&r, "s01_turn");
        if (CHECK(t, r.n == 2 && s && u, "two rows (%d)", r.n)) {
            const double *R = rigid ? R90 : NULL;
            double got[4] = {s->mse_vertex_placed, u->mse_vertex_placed,
                             s->identity_mse_vertex_placed, u->identity_mse_vertex_placed};
            double want[4] = {placed_want(&X, &Ys, R), placed_want(&X, &Yt, R),
                              placed_want(&X, &Ys, NULL), placed_want(&X, &Yt, NULL)};
            check_close(t, rigid ? "J = R: placed errors (shift, turn, identity x2)"
                                 : "J = I: placed errors (shift, turn, identity x2)",
                        got, want, 4, 1e-6, 1e-12);
            const pn_eval_row *exact = rigid ? u : s;   /* the target the model reproduces */
            CHECK(t, exact->mse_vertex <= 1e-10 * exact->mse_vertex_placed && exact->mse_vertex_placed > 0.05,
                  "%s: centred %g, placed %g", exact->name, exact->mse_vertex, exact->mse_vertex_placed);
            for (int k = 0; k < 2; k++) {   /* placed - centred: the same for model and identity */
                const pn_eval_row *w = k ? u : s;
                double a = w->mse_vertex_placed - w->mse_vertex;
                double b = w->identity_mse_vertex_placed - w->identity_mse_vertex;
                check_close(t, "placed - centred, model against identity", &a, &b, 1, 1e-6, 1e-12);
            }
            double mean = 0.5 * (s->mse_vertex_placed + u->mse_vertex_placed);
            check_close(t, "mean placed error", &r.mean.mse_vertex_placed, &mean, 1, 1e-12, 0);
        }
        pn_eval_report_free(&r);
        if (rigid && getenv("PN_PANDAS")) {   /* the command prints and writes them */
            pn_ckpt_meta meta = {0};
            char p[1200], line[4000], out[16384];
            CHECK_OK(t, pn_model_config_to_meta(&M.cfg, &meta));
            snprintf(p, sizeof p, "%s/m.safetensors", dir);
            CHECK_OK(t, pn_model_save(&M, p, &meta));
            pn_ckpt_meta_free(&meta);
            snprintf(line, sizeof line, "cd '%s' && %s eval --model m.safetensors --data . --split "
                     "all --cache '' --json && %s eval --model m.safetensors --data . --split all "
                     "--cache ''", dir, getenv("PN_PANDAS"), getenv("PN_PANDAS"));
            int rc = pn_test_run(t, line, out, sizeof out);
            CHECK(t, rc == 0 && strstr(out, "\"chamfer\": ") && strstr(out, "\"mse_vertex_placed\": ") &&
                  strstr(out, "\"identity_mse_vertex_placed\": ") &&
                  strstr(out, "placed as deform places it") && strstr(out, "id. placed"),
                  "eval --json and text (rc %d):\n%s", rc, out);
        }
        pn_model_free(&M);
    }
    pn_mesh_free(&X);
    pn_mesh_free(&Ys);
    pn_mesh_free(&Yt);
}
