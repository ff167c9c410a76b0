/* tests/test_models.c — the shipped models (models/README.md): each loads by its name through
 * the --model resolver, reconstructs a few held-out poses of ../shared/data (poses of test
 * subjects never trained on) within the error recorded in models/heldout.tsv, and beats the
 * identity baseline there.  Skips, saying so, when the data or the model file is absent.  Nothing
 * is trained here; a few seconds (operators of a handful of meshes, no disk cache). */
#include "test_util.h"
#include "geom/operators.h"
#include "model/model_io.h"
#include "train/evaluate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct {
    char model[32], data[64], subject[16], poses[64];
    int n;
    double mse, identity;
} heldout_row;

/* The row of models/heldout.tsv for a model name ("# ..." lines are comments). */
static bool read_heldout(pn_test_ctx *t, const char *name, heldout_row *row) {
    FILE *f = fopen("models/heldout.tsv", "r");
    if (!CHECK(t, f != NULL, "models/heldout.tsv: cannot open")) return false;
    char line[512];
    bool found = false;
    while (!found && fgets(line, sizeof line, f)) {
        if (line[0] == '#' || line[0] == '\n') continue;
        heldout_row r;
        if (sscanf(line, "%31s %63s %15s %63s %d %lf %lf", r.model, r.data, r.subject, r.poses,
                   &r.n, &r.mse, &r.identity) == 7 && !strcmp(r.model, name)) {
            *row = r;
            found = true;
        }
    }
    fclose(f);
    return CHECK(t, found, "models/heldout.tsv: no row for model '%s'", name);
}

/* A model with the exact zero code returns a held-out neutral X for deform X -> X (per-vertex
 * MSE <= 1e-9 in squared mesh units: the goal of issues 25 and 30; the Poisson solve's round-off
 * is far below). */
static void check_self_deform(pn_test_ctx *t, pn_model *M, const char *path) {
    pn_mesh X;
    pn_operators op;
    pn_model_mesh mX;
    pn_model_ws ws = {0};
    pn_model_source src;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = M->cfg.k_eig;
    if (!CHECK(t, pn_mesh_read(&X, path) == PN_OK, "read %s: %s", path, pn_last_error())) return;
    if (!CHECK(t, pn_operators_init(&op, &X, &oo) == PN_OK, "operators: %s", pn_last_error())) {
        pn_mesh_free(&X);
        return;
    }
    CHECK_OK(t, pn_model_mesh_init(&mX, M, &X, &op));
    CHECK_OK(t, pn_model_encode_source(M, &ws, &mX, &src));
    pn_real *z = pn_malloc_array((size_t)src.r, sizeof *z);
    pn_real *Z = pn_malloc_array((size_t)X.nf * src.r, sizeof *Z);
    double *V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
    CHECK_OK(t, pn_model_encode_code(M, &ws, &src, &mX, z));
    for (int f = 0; f < X.nf; f++) memcpy(Z + (long)f * src.r, z, (size_t)src.r * sizeof *z);
    CHECK_OK(t, pn_model_decode(M, &ws, &mX, &src, Z, NULL, V, NULL));
    double e = 0;
    for (long k = 0; k < 3L * X.nv; k++) e += (V[k] - X.V[k]) * (V[k] - X.V[k]);
    e /= X.nv;
    pn_test_note_error(t, "deform X -> X, per-vertex MSE", e);
    CHECK(t, e <= 1e-9, "deform of %s into itself: per-vertex MSE %.3g", path, e);
    pn_free(z); pn_free(Z); pn_free(V);
    pn_model_source_free(&src);
    pn_model_ws_free(&ws);
    pn_model_mesh_free(&mX);
    pn_operators_free(&op);
    pn_mesh_free(&X);
}

static void check_shipped(pn_test_ctx *t, const char *name) {
    char path[4096], file[64];
    snprintf(file, sizeof file, "models/%s.safetensors", name);
    if (access(file, F_OK) != 0) { pn_test_skip(t, "%s not in this tree", file); return; }
    heldout_row row;
    if (!read_heldout(t, name, &row)) return;
    char probe[200];
    const char *rest = strncmp(row.data, "ict_face", 8) ? "rest" : "neutral";   /* faces */
    snprintf(probe, sizeof probe, "%s/templates/%s_%s.ply", row.data, row.subject, rest);
    if (!pn_test_shared_data(t, probe)) return;                 /* skips when absent */
    const char *tmpl = pn_test_shared_data(t, probe);
    char dir[4096];
    snprintf(dir, sizeof dir, "%.*s", (int)(strlen(tmpl) - strlen(probe) + strlen(row.data)), tmpl);
    /* the name resolves to the shipped file (no $PANDAS_MODELS: the source tree's models/) */
    unsetenv("PANDAS_MODELS");
    CHECK_OK(t, pn_model_resolve(name, path, sizeof path));
    CHECK(t, strstr(path, file) != NULL, "'%s' resolved to %s", name, path);
    pn_model M;
    pn_status s = pn_model_load(&M, name, NULL);
    if (!CHECK(t, s == PN_OK, "load %s: %s", name, pn_last_error())) return;
    pn_eval_options eo;
    pn_eval_options_default(&eo);
    eo.data_dir = dir;
    eo.subjects[PN_SPLIT_TEST] = row.subject;
    eo.poses = row.poses;
    eo.cache_dir = "";
    pn_eval_report r;
    CHECK_OK(t, pn_evaluate(&M, &eo, &r));
    CHECK(t, r.n == row.n, "%s: %d targets %s of %s, heldout.tsv says %d", name, r.n, row.poses,
          row.subject, row.n);
    pn_test_note_error(t, "MSE / recorded - 1", fabs(r.mean.mse_vertex / row.mse - 1));
    CHECK(t, fabs(r.mean.mse_vertex - row.mse) <= 0.01 * row.mse,
          "%s on %s %s: per-vertex MSE %.6g, recorded %.6g", name, row.subject, row.poses,
          r.mean.mse_vertex, row.mse);
    CHECK(t, fabs(r.mean.identity_mse_vertex - row.identity) <= 1e-4 * row.identity,
          "identity baseline %.6g, recorded %.6g (the data changed?)", r.mean.identity_mse_vertex,
          row.identity);
    CHECK(t, r.mean.mse_vertex < r.mean.identity_mse_vertex, "%s: MSE %.3g vs identity %.3g",
          name, r.mean.mse_vertex, r.mean.identity_mse_vertex);
    pn_eval_report_free(&r);
    if (M.cfg.zero_exact) check_self_deform(t, &M, tmpl);
    pn_model_free(&M);
}

PN_TEST(models, hand_reconstructs_heldout_poses) { check_shipped(t, "hand"); }
PN_TEST(models, body_reconstructs_heldout_poses) { check_shipped(t, "body"); }
PN_TEST(models, face_reconstructs_heldout_poses) { check_shipped(t, "face"); }

/* The resolver: a path is used as is; a name is searched in $PANDAS_MODELS first; a missing
 * name is an error naming the folders searched. */
PN_TEST(models, resolver_names_and_paths) {
    char path[4096], file[1800];
    snprintf(file, sizeof file, "%s", pn_test_tmp_path(t, "mine.safetensors"));
    CHECK(t, pn_test_write_file(t, file, "x", 1), "write");
    CHECK_OK(t, pn_model_resolve(file, path, sizeof path));
    CHECK(t, !strcmp(path, file), "a path stays: %s", path);
    CHECK_OK(t, pn_model_resolve("some/where.safetensors", path, sizeof path));
    CHECK(t, !strcmp(path, "some/where.safetensors"), "a path with '/' stays: %s", path);
    setenv("PANDAS_MODELS", pn_test_tmpdir(t), 1);
    CHECK_OK(t, pn_model_resolve("mine", path, sizeof path));
    CHECK(t, !strcmp(path, file), "'mine' found in $PANDAS_MODELS: %s", path);
    CHECK_FAILS(t, pn_model_resolve("no-such-model", path, sizeof path), PN_ERR_IO,
                "$PANDAS_MODELS");
    unsetenv("PANDAS_MODELS");
}

/* Pose families from the names of ../shared/data's sets (evaluate.h). */
PN_TEST(models, pose_families) {
    const struct { const char *pose; pn_pose_family f; } c[] = {
        {"fist", PN_FAMILY_PUBLIC},         {"mh-fight01", PN_FAMILY_PUBLIC},
        {"standing05", PN_FAMILY_PUBLIC},   {"rnd000", PN_FAMILY_RANDOM},
        {"rnd029", PN_FAMILY_RANDOM},       {"rnd", PN_FAMILY_PUBLIC},
        {"rndx1", PN_FAMILY_PUBLIC},        {"index-flex", PN_FAMILY_PART},
        {"fight01-armsonly", PN_FAMILY_PART}, {"fly01-larmonly", PN_FAMILY_PART},
        {"fist-t025", PN_FAMILY_SEQUENCE},  {"run01-t075", PN_FAMILY_SEQUENCE},
        {"t050", PN_FAMILY_PUBLIC},         {"fist-t", PN_FAMILY_PUBLIC},
        {"a-tb", PN_FAMILY_PUBLIC},
    };
    for (size_t i = 0; i < sizeof c / sizeof c[0]; i++)
        CHECK(t, pn_pose_family_of(c[i].pose) == c[i].f, "%s: %s, want %s", c[i].pose,
              pn_pose_family_name(pn_pose_family_of(c[i].pose)), pn_pose_family_name(c[i].f));
    CHECK(t, !strcmp(pn_pose_family_name(PN_FAMILY_SEQUENCE), "sequence"), "names");
}
