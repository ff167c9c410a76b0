/* tests/test_synth_dataset.c — `pandas synth` datasets end to end: the layout passes the dataset
 * checker (every target registered to its template, labels in range), splits by identity,
 * sequences start and end exactly at their endpoint poses (file bytes), remeshed variants have
 * another triangulation, identities have different connectivity, the same seed gives
 * byte-identical files and another seed other identities; the CLI's usage errors.
 */
#include "test_util.h"
#include "core/fileio.h"
#include "data/dataset.h"
#include "core/npy.h"
#include "mesh/mesh.h"
#include "synth/synth.h"

#include <cjson/cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void small_hand(pn_synth_config *c, uint64_t seed) {
    pn_synth_config_default(c, PN_SYNTH_HAND);
    c->identities = 3;
    c->poses = 3;
    c->sequences = 2;
    c->frames = 4;
    c->vertices = 500;
    c->remeshed = 2;
    c->seed = seed;
}

static int same_file(const char *a, const char *b) {
    unsigned char *x = NULL, *y = NULL;
    size_t nx = 0, ny = 0;
    int same = pn_read_file(a, (size_t)1 << 30, &x, &nx) == PN_OK &&
               pn_read_file(b, (size_t)1 << 30, &y, &ny) == PN_OK && nx == ny && !memcmp(x, y, nx);
    pn_free(x);
    pn_free(y);
    return same;
}

static cJSON *read_json(pn_test_ctx *t, const char *path) {
    unsigned char *text = NULL;
    size_t n = 0;
    CHECK_OK(t, pn_read_file(path, (size_t)1 << 26, &text, &n));
    cJSON *j = text ? cJSON_Parse((const char *)text) : NULL;
    pn_free(text);
    CHECK(t, j != NULL, "%s parses", path);
    return j;
}

PN_TEST(synth, dataset_layout) {
    char dir[1024], p1[2048], p2[2048];
    snprintf(dir, sizeof dir, "%s", pn_test_tmp_path(t, "hand"));
    pn_synth_config c;
    small_hand(&c, 5);
    CHECK_OK(t, pn_synth_generate(&c, dir));
    pn_dataset d;
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    if (!d.subjects) return;
    const pn_synth_skeleton *sk = pn_synth_skeleton_get(PN_SYNTH_HAND);
    CHECK(t, d.n_subjects == 3 && d.from_manifest, "%d subjects", d.n_subjects);
    CHECK(t,
          d.subjects[0].split == PN_SPLIT_TRAIN && d.subjects[1].split == PN_SPLIT_VAL &&
              d.subjects[2].split == PN_SPLIT_TEST,
          "splits by identity");
    CHECK(t, d.n_parts == sk->nparts && !strcmp(d.parts[2], "index"), "parts named");
    CHECK(t, d.n_sequences == 2, "%d sequences", d.n_sequences);
    /* named + random poses, then (test subject) sequence frames, then the part-restricted poses */
    int npart = c.partials < c.poses ? c.partials : c.poses;
    int nt = sk->n_named + c.poses + npart;
    CHECK(t, d.subjects[0].n_targets == nt && d.subjects[2].n_targets == nt + c.frames,
          "targets: %d and %d", d.subjects[0].n_targets, d.subjects[2].n_targets);
    pn_dataset_report r;
    CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
    CHECK(t, r.n_problems == 0 && r.n_checked > 3 * nt, "checker: %d files, %d problems%s%s",
          r.n_checked, r.n_problems, r.n_problems ? ": " : "",
          r.n_problems ? r.problems[0].message : "");
    /* identities have their own connectivity */
    CHECK(t,
          r.subject_nv &&
              (r.subject_nv[0] != r.subject_nv[1] || r.subject_nv[1] != r.subject_nv[2]),
          "vertex counts %d %d %d", r.subject_nv ? r.subject_nv[0] : 0,
          r.subject_nv ? r.subject_nv[1] : 0, r.subject_nv ? r.subject_nv[2] : 0);
    /* labels: one per face, in range, every part present */
    pn_npy lab;
    snprintf(p1, sizeof p1, "%s/labels/s01_parts.npy", dir);
    CHECK_OK(t, pn_npy_read_int32(&lab, p1));
    if (lab.data) {
        int cnt[8] = {0}, ok = lab.n == r.subject_nf[0];
        for (int64_t f = 0; f < lab.n; f++) {
            int v = ((int32_t *)lab.data)[f];
            ok &= v >= 0 && v < sk->nparts;
            if (v >= 0 && v < 8) cnt[v]++;
        }
        CHECK(t, ok && cnt[0] && cnt[1] && cnt[5], "labels: %ld entries for %d faces", (long)lab.n,
              r.subject_nf[0]);
    }
    pn_npy_free(&lab);
    pn_dataset_report_free(&r);
    /* sequences: t from 0 to 1, endpoints byte-identical to the poses they interpolate */
    snprintf(p1, sizeof p1, "%s/dataset.json", dir);
    cJSON *j = read_json(t, p1);
    cJSON *gs = cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(j, "generator"),
                                                 "sequence_endpoints");
    for (int q = 0; q < d.n_sequences; q++) {
        const pn_dataset_sequence *s = &d.sequences[q];
        CHECK(t,
              s->n_frames == c.frames && s->frames[0].t == 0 && s->frames[s->n_frames - 1].t == 1,
              "%s: %d frames from t %g to %g", s->name, s->n_frames, s->frames[0].t,
              s->frames[s->n_frames - 1].t);
        cJSON *g = cJSON_GetArrayItem(gs, q);
        const char *from = cJSON_GetStringValue(cJSON_GetObjectItem(g, "from"));
        const char *to = cJSON_GetStringValue(cJSON_GetObjectItem(g, "to"));
        if (!CHECK(t, from && to, "sequence %d endpoints recorded", q)) continue;
        snprintf(p1, sizeof p1, "%s/%s", dir, s->frames[0].file);
        snprintf(p2, sizeof p2, "%s/%s", dir, from);
        CHECK(t, same_file(p1, p2), "%s equals %s", s->frames[0].file, from);
        snprintf(p1, sizeof p1, "%s/%s", dir, s->frames[s->n_frames - 1].file);
        snprintf(p2, sizeof p2, "%s/%s", dir, to);
        CHECK(t, same_file(p1, p2), "%s equals %s", s->frames[s->n_frames - 1].file, to);
        snprintf(p1, sizeof p1, "%s/%s", dir, s->frames[1].file);
        CHECK(t, !same_file(p1, p2), "an intermediate frame differs from the endpoint");
    }
    cJSON_Delete(j);
    /* remeshed variant: another triangulation of the same identity, posed the same way */
    pn_mesh a = {0}, b = {0}, rb = {0};
    snprintf(p1, sizeof p1, "%s/templates/s01_rest.ply", dir);
    CHECK_OK(t, pn_mesh_read(&a, p1));
    snprintf(p1, sizeof p1, "%s/remeshed/s01_rest.ply", dir);
    CHECK_OK(t, pn_mesh_read(&b, p1));
    snprintf(p1, sizeof p1, "%s/remeshed/s01_thumb-flex.ply", dir);
    CHECK_OK(t, pn_mesh_read(&rb, p1));
    CHECK(t, a.nv && b.nv > a.nv, "remeshed %d vertices vs %d", b.nv, a.nv);
    CHECK_OK(t, pn_mesh_same_connectivity(&b, &rb, "remeshed thumb-flex"));
    pn_mesh_topology ta, tb;
    if (a.nv && b.nv) {
        CHECK_OK(t, pn_mesh_topology_compute(&ta, &a));
        CHECK_OK(t, pn_mesh_topology_compute(&tb, &b));
        CHECK(t, fabs(ta.area / tb.area - 1) < 0.02, "same surface: areas %g and %g", ta.area,
              tb.area);
    }
    pn_mesh_free(&a);
    pn_mesh_free(&b);
    pn_mesh_free(&rb);
    pn_dataset_free(&d);
}

/* Compares every file of the first nsub folders of {., templates, poses, labels, masks,
 * remeshed} of a and b; returns the number compared. */
static int compare_trees_sub(pn_test_ctx *t, const char *a, const char *b, int nsub, int *differ) {
    static const char *const sub[] = {".", "templates", "poses", "labels", "masks", "remeshed"};
    int n = 0;
    *differ = 0;
    for (int k = 0; k < nsub; k++) {
        char da[2048], fa[3072], fb[3072];
        snprintf(da, sizeof da, "%s/%s", a, sub[k]);
        DIR *dp = opendir(da);
        if (!CHECK(t, dp != NULL, "%s exists", da)) continue;
        struct dirent *e;
        while ((e = readdir(dp))) {
            if (e->d_name[0] == '.' || !strchr(e->d_name, '.')) continue;
            snprintf(fa, sizeof fa, "%s/%s/%s", a, sub[k], e->d_name);
            snprintf(fb, sizeof fb, "%s/%s/%s", b, sub[k], e->d_name);
            if (!same_file(fa, fb)) {
                if (!*differ) pn_test_note_error(t, "first differing file", n);
                (*differ)++;
            }
            n++;
        }
        closedir(dp);
    }
    return n;
}

static int compare_trees(pn_test_ctx *t, const char *a, const char *b, int *differ) {
    return compare_trees_sub(t, a, b, 6, differ);
}

PN_TEST(synth, dataset_deterministic) {
    char a[1024], b[1024], c2[1024], p1[2048], p2[2048];
    snprintf(a, sizeof a, "%s", pn_test_tmp_path(t, "a"));
    snprintf(b, sizeof b, "%s", pn_test_tmp_path(t, "b"));
    snprintf(c2, sizeof c2, "%s", pn_test_tmp_path(t, "c"));
    pn_synth_config c;
    small_hand(&c, 9);
    c.identities = 2;
    c.poses = 2;
    c.frames = 3;
    c.vertices = 400;
    c.remeshed = 1;
    CHECK_OK(t, pn_synth_generate(&c, a));
    CHECK_OK(t, pn_synth_generate(&c, b));
    int differ, n = compare_trees(t, a, b, &differ);
    /* per subject: template, named + random + part-restricted poses, labels, one mask per part,
     * remeshed rest,
     * labels and poses; sequence frames; the manifest */
    const pn_synth_skeleton *sk = pn_synth_skeleton_get(PN_SYNTH_HAND);
    int npart = c.partials < c.poses ? c.partials : c.poses;   /* part-restricted poses */
    int want = c.identities * (1 + sk->n_named + c.poses + npart + 1 + sk->nparts + 2 + c.remeshed) +
               c.sequences * c.frames + 1;
    CHECK(t, n == want && differ == 0, "same seed: %d of %d files differ (%d expected)", differ, n,
          want);
    c.seed = 10;
    CHECK_OK(t, pn_synth_generate(&c, c2));
    for (int i = 1; i <= 2; i++) {
        snprintf(p1, sizeof p1, "%s/templates/s%02d_rest.ply", a, i);
        snprintf(p2, sizeof p2, "%s/templates/s%02d_rest.ply", c2, i);
        CHECK(t, !same_file(p1, p2), "another seed gives another identity s%02d", i);
    }
    cJSON *ja = NULL, *jc = NULL;
    snprintf(p1, sizeof p1, "%s/dataset.json", a);
    snprintf(p2, sizeof p2, "%s/dataset.json", c2);
    ja = read_json(t, p1);
    jc = read_json(t, p2);
    cJSON *sa =
        cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(
                               cJSON_GetObjectItemCaseSensitive(ja, "generator"), "subject_stats"),
                           0);
    cJSON *sc =
        cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(
                               cJSON_GetObjectItemCaseSensitive(jc, "generator"), "subject_stats"),
                           0);
    double xa = cJSON_GetNumberValue(cJSON_GetObjectItem(sa, "scale"));
    double xc = cJSON_GetNumberValue(cJSON_GetObjectItem(sc, "scale"));
    CHECK(t, xa == xa && xc == xc && xa != xc, "identity scales %g and %g", xa, xc);
    cJSON_Delete(ja);
    cJSON_Delete(jc);
}

PN_TEST(synth, dataset_body) {
    char dir[1024];
    snprintf(dir, sizeof dir, "%s", pn_test_tmp_path(t, "body"));
    pn_synth_config c;
    pn_synth_config_default(&c, PN_SYNTH_BODY);
    c.identities = 1;
    c.poses = 1;
    c.sequences = 1;
    c.frames = 2;
    c.vertices = 700;
    c.remeshed = 0;
    CHECK_OK(t, pn_synth_generate(&c, dir));
    pn_dataset d;
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    if (!d.subjects) return;
    pn_dataset_report r;
    CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
    CHECK(t, r.n_problems == 0 && d.n_subjects == 1 && d.subjects[0].split == PN_SPLIT_TRAIN,
          "body set: %d problems", r.n_problems);
    CHECK(t, d.n_parts == 6 && !strcmp(d.parts[2], "larm"), "body parts");
    char p[2048];
    snprintf(p, sizeof p, "%s/poses/s01_rknee-lift.ply", dir);
    pn_mesh m = {0};
    CHECK_OK(t, pn_mesh_read(&m, p));
    pn_mesh_topology tp;
    if (m.nv) {
        CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
        CHECK(t, tp.closed && tp.genus == 0 && tp.n_components == 1, "posed body closed, genus %d",
              tp.genus);
    }
    pn_mesh_free(&m);
    pn_dataset_report_free(&r);
    pn_dataset_free(&d);
}

PN_TEST(synth, config_errors) {
    pn_synth_config c;
    pn_synth_config_default(&c, PN_SYNTH_HAND);
    c.frames = 1;
    CHECK_FAILS(t, pn_synth_generate(&c, pn_test_tmp_path(t, "x")), PN_ERR_INVALID,
                "frames 1 >= 2");
    pn_synth_config_default(&c, PN_SYNTH_HAND);
    c.seed = (uint64_t)1 << 60;
    CHECK_FAILS(t, pn_synth_generate(&c, pn_test_tmp_path(t, "x")), PN_ERR_INVALID, "seed < 2^53");
}

static int run_env(pn_test_ctx *t, const char *env, const char *args, char *out, size_t n) {
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "%s %s synth %s", env, getenv("PN_PANDAS"), args);
    return pn_test_run(t, cmd, out, n);
}

static int run(pn_test_ctx *t, const char *args, char *out, size_t n) {
    return run_env(t, "", args, out, n);
}

PN_TEST(synth, cli) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char out[16384], args[2048];
    CHECK(t,
          run(t, "--help", out, sizeof out) == 0 && strstr(out, "--identities") &&
              strstr(out, "index-flex"),
          "--help: %.200s", out);
    CHECK(t, run(t, "cube --out x", out, sizeof out) == 2 && strstr(out, "unknown shape"),
          "bad shape: %s", out);
    CHECK(t, run(t, "hand", out, sizeof out) == 2 && strstr(out, "--out"), "no --out: %s", out);
    CHECK(t, run(t, "hand --out x --frames 1", out, sizeof out) == 2, "--frames 1: %s", out);
    snprintf(args, sizeof args,
             "body --out %s --identities 1 --poses 0 --sequences 0 --vertices 400 "
             "--remeshed 0 --quiet",
             pn_test_tmp_path(t, "cli"));
    CHECK(t, run(t, args, out, sizeof out) == 0, "small body: %s", out);
    char p[2048];
    snprintf(p, sizeof p, "%s/templates/s01_rest.ply", pn_test_tmp_path(t, "cli"));
    pn_mesh m = {0};
    CHECK_OK(t, pn_mesh_read(&m, p));
    pn_mesh_free(&m);
    /* the bytes do not depend on the number of threads building the identities */
    char d1[1024], d2[1024];
    snprintf(d1, sizeof d1, "%s", pn_test_tmp_path(t, "th1"));
    snprintf(d2, sizeof d2, "%s", pn_test_tmp_path(t, "th2"));
    snprintf(args, sizeof args,
             "hand --out %s --identities 2 --poses 1 --sequences 1 --frames 2 "
             "--vertices 300 --remeshed 0",
             d1);
    CHECK(t, run_env(t, "OMP_NUM_THREADS=1", args, out, sizeof out) == 0, "1 thread: %s", out);
    snprintf(args, sizeof args,
             "hand --out %s --identities 2 --poses 1 --sequences 1 --frames 2 "
             "--vertices 300 --remeshed 0",
             d2);
    CHECK(t, run_env(t, "OMP_NUM_THREADS=2", args, out, sizeof out) == 0, "2 threads: %s", out);
    int differ, nfiles = compare_trees_sub(t, d1, d2, 5, &differ);
    CHECK(t, nfiles > 20 && differ == 0, "1 vs 2 threads: %d of %d files differ", differ, nfiles);
}
