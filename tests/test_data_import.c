/* tests/test_data_import.c — COMA and DFAUST importers on fixtures built here (PLY folders with
 * pn_mesh_write, HDF5 registrations with libhdf5), export to the reference layout, and the
 * training-pair loader (split, seeded shuffle, RAM budget, operator bundles from the cache). */
#include "test_util.h"
#include "data/import.h"
#include "data/loader.h"
#include "core/fileio.h"
#include "mesh/mesh.h"

#include <cjson/cJSON.h>
#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

/* ---- fixtures ------------------------------------------------------------------------------ */

/* Strip of (n+1) x 2 vertices starting at vertex `first` of m (faces from face `f0`). */
static void put_strip(pn_mesh *m, int first, int f0, int n, double off) {
    for (int i = 0; i <= n; i++)
        for (int j = 0; j < 2; j++) {
            double *v = m->V + 3 * (first + 2 * i + j);
            v[0] = i; v[1] = j; v[2] = off + 0.1 * i * j;
        }
    for (int i = 0; i < n; i++) {
        int a = first + 2 * i, b = a + 1, c = a + 2, e = a + 3;
        int32_t *f = m->F + 3 * (f0 + 2 * i);
        f[0] = a; f[1] = c; f[2] = b; f[3] = b; f[4] = c; f[5] = e;
    }
}

/* A tetrahedron (an "eyeball") at vertices first..first+3, faces f0..f0+3. */
static void put_tet(pn_mesh *m, int first, int f0, double x) {
    static const double P[4][3] = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
    static const int T[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    for (int k = 0; k < 4; k++) {
        for (int c = 0; c < 3; c++) m->V[3 * (first + k) + c] = P[k][c] + (c == 0 ? x : 0.5);
        for (int c = 0; c < 3; c++) m->F[3 * (f0 + k) + c] = first + T[k][c];
    }
}

/* COMA face: eyeball (v 0..3), strip of 14 vertices (v 4..17), eyeball (v 18..21). */
static void coma_face(pn_mesh *m, double off) {
    pn_mesh_alloc(m, 22, 20, 0);
    put_tet(m, 0, 0, 2.0);
    put_strip(m, 4, 4, 6, off);
    put_tet(m, 18, 16, 4.0);
}

static const char *coma_subj[2] = {"FaceTalk_170725_00137_TA", "FaceTalk_170728_00140_TA"};
static const char *coma_expr[2] = {"bareteeth", "mouth_extreme"};

static void make_coma(pn_test_ctx *t, const char *src) {
    for (int s = 0; s < 2; s++)
        for (int e = 0; e < 2; e++) {
            char p[2048];
            snprintf(p, sizeof p, "%.900s/%s/%s", src, coma_subj[s], coma_expr[e]);
            pn_mkdir_p(p);
            for (int f = 1; f <= 4; f++) {
                snprintf(p, sizeof p, "%.900s/%s/%s/%s.%06d.ply", src, coma_subj[s], coma_expr[e],
                         coma_expr[e], f);
                pn_mesh m;
                coma_face(&m, 10 * s + e + 0.25 * f);
                CHECK_OK(t, pn_mesh_write(&m, p, NULL, NULL));
                pn_mesh_free(&m);
            }
        }
}

PN_TEST(data, import_coma) {
    const char *src = pn_test_tmp_path(t, "coma");
    char srcb[1024], outb[1024];
    snprintf(srcb, sizeof srcb, "%s", src);
    snprintf(outb, sizeof outb, "%s", pn_test_tmp_path(t, "out"));
    make_coma(t, srcb);
    pn_import_coma_options o = {.max_frames = 3, .min_component_fraction = 0.5};
    pn_dataset d, e;
    CHECK_OK(t, pn_import_coma_open(&d, srcb, &o));
    CHECK(t, d.n_subjects == 2 && !strcmp(d.subjects[0].id, "FaceTalk-170725-00137-TA"),
          "%d subjects, '_' replaced", d.n_subjects);
    CHECK(t, d.subjects[0].n_targets == 6 && d.n_sequences == 4, "%d targets, %d sequences",
          d.subjects[0].n_targets, d.n_sequences);
    CHECK(t, !strcmp(d.subjects[0].tmpl.name, "FaceTalk-170725-00137-TA_bareteeth-000001"),
          "neutral %s", d.subjects[0].tmpl.name);
    /* frames kept: 1, 3, 4 of 4 (3 evenly spaced) */
    CHECK(t, !strcmp(d.subjects[1].targets[4].name, "FaceTalk-170728-00140-TA_mouth-extreme-000003"),
          "target name %s", d.subjects[1].targets[4].name);
    CHECK(t, d.remap && d.remap_nv_in == 22 && d.remap[0] == -1 && d.remap[4] == 0 &&
             d.remap[17] == 13 && d.remap[21] == -1, "eyeballs dropped");
    CHECK_OK(t, pn_dataset_export(&d, outb, NULL));
    CHECK_OK(t, pn_dataset_open(&e, outb, NULL));
    CHECK(t, e.from_manifest && e.n_subjects == 2 && e.subjects[1].n_targets == 6 && e.n_sequences == 4,
          "exported: %d subjects", e.n_subjects);
    CHECK(t, e.subjects[0].split == PN_SPLIT_TRAIN && e.subjects[1].split == PN_SPLIT_TEST, "splits");
    CHECK(t, e.n_sequences == 4 && e.sequences[3].n_frames == 3 && e.sequences[3].frames[1].t == 0.5 &&
             !strcmp(e.sequences[3].frames[1].file, "poses/FaceTalk-170728-00140-TA_mouth-extreme-000003.ply"),
          "sequence re-pointed: %s", e.n_sequences == 4 ? e.sequences[3].frames[1].file : "");
    pn_dataset_report r;
    CHECK_OK(t, pn_dataset_check(&e, &r, NULL));
    CHECK(t, r.n_checked == 14 && r.n_problems == 0, "%d checked, %d problems", r.n_checked, r.n_problems);
    pn_dataset_report_free(&r);
    /* the expected mesh: the strip alone, vertices renumbered 4..17 -> 0..13 */
    pn_mesh got, want;
    pn_mesh_alloc(&want, 14, 12, 0);
    put_strip(&want, 0, 0, 6, 10 * 1 + 1 + 0.25 * 3);
    CHECK_OK(t, pn_dataset_item_read(&e, &e.subjects[1].targets[4], &got));
    CHECK(t, got.nv == 14 && got.nf == 12 && !memcmp(got.F, want.F, sizeof(int32_t) * 36), "faces re-indexed");
    if (got.nv == 14) check_close(t, "V", got.V, want.V, 42, 1e-7, 0);
    pn_mesh_free(&got);
    /* in place reads the same */
    CHECK_OK(t, pn_dataset_item_read(&d, &d.subjects[1].targets[4], &got));
    if (got.nv == 14) check_close(t, "V in place", got.V, want.V, 42, 1e-7, 0);
    pn_mesh_free(&got);
    pn_mesh_free(&want);
    pn_dataset_free(&e);
    pn_dataset_free(&d);
    /* neutral choice and its errors */
    o = (pn_import_coma_options){.neutral = "mouth_extreme/mouth_extreme.000002", .every = 2};
    CHECK_OK(t, pn_import_coma_open(&d, srcb, &o));
    CHECK(t, !strcmp(d.subjects[0].tmpl.path, "FaceTalk_170725_00137_TA/mouth_extreme/mouth_extreme.000002.ply") &&
             d.subjects[0].n_targets == 4 && d.remap == NULL, "neutral %s", d.subjects[0].tmpl.path);
    pn_dataset_free(&d);
    o.neutral = "smile";
    CHECK_FAILS(t, pn_import_coma_open(&d, srcb, &o), PN_ERR_INVALID, "no expression \"smile\"");
    o.neutral = "bareteeth/x";
    CHECK_FAILS(t, pn_import_coma_open(&d, srcb, &o), PN_ERR_INVALID, "no frame \"x\"");
    CHECK_FAILS(t, pn_import_coma_open(&d, outb, NULL), PN_ERR_INVALID, "out/poses: no expression folders");
    /* "x_y" and "x-y" both become "x-y": the export refuses to overwrite */
    char two[1100], p[1200];
    snprintf(two, sizeof two, "%s", pn_test_tmp_path(t, "two"));
    const char *ex2[2] = {"x_y", "x-y"};
    for (int k = 0; k < 2; k++) {
        snprintf(p, sizeof p, "%s/S/%s", two, ex2[k]);
        pn_mkdir_p(p);
        snprintf(p, sizeof p, "%s/S/%s/f.ply", two, ex2[k]);
        coma_face(&got, 0);
        CHECK_OK(t, pn_mesh_write(&got, p, NULL, NULL));
        pn_mesh_free(&got);
    }
    CHECK_OK(t, pn_import_coma_open(&d, two, NULL));
    CHECK_FAILS(t, pn_dataset_export(&d, outb, NULL), PN_ERR_INVALID, "would both be written as poses/S_x-y-f.ply");
    pn_dataset_free(&d);
}

/* ---- DFAUST -------------------------------------------------------------------------------- */

static const int dnv = 8, dT = 5;

static float dval(int subj, int seq, int i, int c, int f) {
    static const float base[8][3] = {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0.1f},
                                     {2, 0, 0}, {2, 1, 0.2f}, {3, 0, 0}, {3, 1, 0.3f}};
    return base[i][c] + (c == 2 ? 0.5f * f + 0.125f * seq : 0) + (c == 0 ? 10.0f * subj : 0);
}

static void h5_write(hid_t file, const char *name, int subj, int seq, int cols) {
    hsize_t dims[3] = {(hsize_t)dnv, (hsize_t)cols, (hsize_t)dT};
    float buf[8 * 4 * 5];
    for (int i = 0; i < dnv; i++)
        for (int c = 0; c < cols; c++)
            for (int f = 0; f < dT; f++) buf[(i * cols + c) * dT + f] = dval(subj, seq, i, c % 3, f);
    hid_t sp = H5Screate_simple(3, dims, NULL);
    hid_t ds = H5Dcreate2(file, name, H5T_IEEE_F32LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
    H5Dclose(ds);
    H5Sclose(sp);
}

static void h5_faces(hid_t file) {
    static const int32_t F[6][3] = {{0, 2, 1}, {1, 2, 3}, {2, 4, 3}, {3, 4, 5}, {4, 6, 5}, {5, 6, 7}};
    hsize_t dims[2] = {6, 3};
    hid_t sp = H5Screate_simple(2, dims, NULL);
    hid_t ds = H5Dcreate2(file, "faces", H5T_STD_I32LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(ds, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, F);
    H5Dclose(ds);
    H5Sclose(sp);
}

static void make_dfaust(const char *dir) {
    char p[1024];
    snprintf(p, sizeof p, "%s/registrations_m.hdf5", dir);
    hid_t f = H5Fcreate(p, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    h5_faces(f);
    h5_write(f, "50002_running_on_spot", 0, 1, 3);
    h5_write(f, "50002_jumping_jacks", 0, 0, 3);
    H5Fclose(f);
    snprintf(p, sizeof p, "%s/registrations_f.hdf5", dir);
    f = H5Fcreate(p, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    h5_faces(f);
    h5_write(f, "50004_one_leg_jump", 1, 0, 3);
    h5_write(f, "50004_punching", 1, 1, 3);
    H5Fclose(f);
}

static void expect_frame(pn_test_ctx *t, const pn_mesh *m, int subj, int seq, int f) {
    double want[24];
    for (int i = 0; i < dnv; i++)
        for (int c = 0; c < 3; c++) want[3 * i + c] = dval(subj, seq, i, c, f);
    CHECK(t, m->nv == dnv && m->nf == 6 && m->F[3] == 1 && m->F[17] == 7, "mesh %d x %d", m->nv, m->nf);
    if (m->nv == dnv) check_close(t, "frame V", m->V, want, 24, 0, 1e-6);
}

PN_TEST(data, import_dfaust) {
    char src[1024], out[1024];
    snprintf(src, sizeof src, "%s", pn_test_tmp_path(t, "dfaust"));
    snprintf(out, sizeof out, "%s", pn_test_tmp_path(t, "out"));
    pn_mkdir_p(src);
    make_dfaust(src);
    pn_import_dfaust_options o;
    pn_import_dfaust_options_default(&o);
    CHECK(t, o.first == 100 && o.frames == 20, "paper defaults");
    o.first = 4;
    o.frames = 2;            /* frames 0 and 2 of the first 4 */
    pn_dataset d, e;
    CHECK_OK(t, pn_import_dfaust_open(&d, src, &o));
    CHECK(t, d.n_subjects == 2 && !strcmp(d.subjects[0].id, "50002") && !strcmp(d.subjects[1].id, "50004"),
          "%d subjects", d.n_subjects);
    CHECK(t, d.n_subjects == 2 && d.subjects[0].n_targets == 4 && d.subjects[1].n_targets == 4 &&
             d.n_sequences == 4, "targets, sequences");
    if (d.n_subjects == 2) {
        const pn_dataset_subject *b = &d.subjects[1];
        CHECK(t, !strcmp(b->tmpl.name, "50004_one-leg-jump-f0000") && !strcmp(b->targets[3].name, "50004_punching-f0002"),
              "names %s %s", b->tmpl.name, b->targets[3].name);
        pn_mesh m;
        CHECK_OK(t, pn_dataset_item_read(&d, &b->targets[3], &m));
        expect_frame(t, &m, 1, 1, 2);
        pn_mesh_free(&m);
        CHECK_OK(t, pn_dataset_item_read(&d, &d.subjects[0].tmpl, &m));
        expect_frame(t, &m, 0, 0, 0);
        pn_mesh_free(&m);
    }
    pn_dataset_report r;
    CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
    CHECK(t, r.n_checked == 10 && r.n_problems == 0, "in place: %d checked, %d problems", r.n_checked, r.n_problems);
    pn_dataset_report_free(&r);
    CHECK_FAILS(t, pn_manifest_write(&d, pn_test_tmp_path(t, "m.json")), PN_ERR_INVALID, "import it");
    CHECK_OK(t, pn_dataset_export(&d, out, NULL));
    CHECK_OK(t, pn_dataset_open(&e, out, NULL));
    CHECK(t, e.n_subjects == 2 && e.subjects[0].n_targets == 4 && e.n_sequences == 4 &&
             e.sequences[0].frames[1].target == 1 && e.sequences[0].frames[1].t == 1.0, "exported");
    if (e.n_subjects == 2) {
        pn_mesh m;
        CHECK_OK(t, pn_dataset_item_read(&e, &e.subjects[1].targets[3], &m));
        expect_frame(t, &m, 1, 1, 2);
        pn_mesh_free(&m);
    }
    pn_dataset_free(&e);
    pn_dataset_free(&d);
    /* neutral choice */
    o.neutral = "punching:3";
    CHECK_FAILS(t, pn_import_dfaust_open(&d, src, &o), PN_ERR_INVALID, "subject 50002 has no sequence \"punching:3\"");
    char one[1100];
    snprintf(one, sizeof one, "%s/registrations_f.hdf5", src);
    CHECK_OK(t, pn_import_dfaust_open(&d, one, &o));
    CHECK(t, d.n_subjects == 1 && d.subjects[0].tmpl.h5_frame == 3, "neutral frame 3");
    pn_dataset_free(&d);
    o.neutral = "punching:7";
    CHECK_FAILS(t, pn_import_dfaust_open(&d, one, &o), PN_ERR_INVALID, "neutral frame 7 outside [0, 5)");
    /* wrong shape, no faces */
    char bad[1100];
    snprintf(bad, sizeof bad, "%s/bad.hdf5", src);
    hid_t f = H5Fcreate(bad, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    h5_faces(f);
    h5_write(f, "50009_bad", 2, 0, 4);
    H5Fclose(f);
    CHECK_FAILS(t, pn_import_dfaust_open(&d, bad, NULL), PN_ERR_FORMAT,
                "bad.hdf5: dataset \"50009_bad\" has shape 8 x 4 x 5, expected vertices x 3 x frames");
    f = H5Fcreate(bad, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    h5_write(f, "50009_ok", 2, 0, 3);
    H5Fclose(f);
    CHECK_FAILS(t, pn_import_dfaust_open(&d, bad, NULL), PN_ERR_FORMAT, "no dataset \"faces\"");
    CHECK_FAILS(t, pn_import_dfaust_open(&d, out, NULL), PN_ERR_IO, "neither registrations_m.hdf5");
}

/* ---- loader -------------------------------------------------------------------------------- */

PN_TEST(data, loader_split_shuffle_budget) {
    const char *dir = pn_test_shared_data(t, "mh_hand");
    if (!dir) return;
    char root[512];
    snprintf(root, sizeof root, "%s", dir);
    pn_dataset d;
    CHECK_OK(t, pn_dataset_open(&d, root, NULL));
    pn_loader L, M;
    pn_loader_options o = {.split = PN_SPLIT_TRAIN, .shuffle = 1, .seed = 42, .budget_bytes = 0};
    CHECK_OK(t, pn_loader_init(&L, &d, &o));
    CHECK(t, L.n_pairs == 58, "%d train pairs", L.n_pairs);
    int seen[58] = {0}, first[58], n = 0, has = 1, in_order = 1;
    pn_pair p;
    while (has) {
        CHECK_OK(t, pn_loader_next(&L, &p, &has));
        if (!has) break;
        CHECK(t, p.X->nv == 800 && p.Y->nv == 800 && p.Y != p.X && p.ops_X == NULL, "pair meshes");
        CHECK(t, p.index >= 0 && p.index < 58 && !strncmp(p.name, p.subject_id, strlen(p.subject_id)),
              "pair %s of %s", p.name, p.subject_id);
        if (p.index < 58) seen[p.index]++;
        if (n < 58) first[n] = p.index;
        in_order &= p.index == n;
        n++;
    }
    int once = 1;
    for (int i = 0; i < 58; i++) once &= seen[i] == 1;
    CHECK(t, n == 58 && once && !in_order, "every pair once per epoch, shuffled");
    CHECK(t, L.stats.reads == 58 && L.stats.hits == 0, "budget 0: %ld reads", L.stats.reads);
    /* the same seed and epoch give the same order; another epoch another order */
    o.budget_bytes = PN_LOADER_KEEP_ALL;
    CHECK_OK(t, pn_loader_init(&M, &d, &o));
    int same = 1;
    for (int i = 0; i < 58; i++) {
        CHECK_OK(t, pn_loader_next(&M, &p, &has));
        same &= p.index == first[i];
    }
    CHECK(t, same, "same seed, same order");
    pn_loader_epoch(&M, 1);
    int differ = 0;
    for (int i = 0; i < 58; i++) {
        CHECK_OK(t, pn_loader_next(&M, &p, &has));
        differ += p.index != first[i];
    }
    CHECK(t, differ > 10 && M.stats.reads == 58 && M.stats.hits == 58 && M.stats.bytes_cached > 58 * 800 * 24,
          "epoch 1 differs (%d), served from RAM (%ld hits)", differ, M.stats.hits);
    pn_loader_free(&M);
    pn_loader_free(&L);
    o = (pn_loader_options){.split = PN_SPLIT_VAL};
    CHECK_OK(t, pn_loader_init(&L, &d, &o));
    CHECK_OK(t, pn_loader_get(&L, 0, &p));
    CHECK(t, L.n_pairs == 29 && !strcmp(p.subject_id, "h03") && !strcmp(p.name, "h03_callme"),
          "val split: %d pairs, first %s", L.n_pairs, p.name);
    pn_loader_free(&L);
    pn_dataset_free(&d);
}

PN_TEST(data, loader_operators_cache) {
    char src[1024];
    snprintf(src, sizeof src, "%s", pn_test_tmp_path(t, "dfaust"));
    pn_mkdir_p(src);
    make_dfaust(src);
    pn_import_dfaust_options io;
    pn_import_dfaust_options_default(&io);
    pn_dataset d;
    CHECK_OK(t, pn_import_dfaust_open(&d, src, &io));
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 3;
    char cache[1024];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    pn_loader_options o = {.split = PN_SPLIT_ALL, .with_operators = 1, .ops_opts = &oo,
                           .cache_dir = cache, .budget_bytes = 0};
    pn_loader L;
    CHECK_OK(t, pn_loader_init(&L, &d, &o));
    CHECK(t, L.n_pairs == 20, "%d pairs (2 subjects x 2 motions x 5 frames)", L.n_pairs);
    pn_pair p;
    int has = 1, n = 0;
    while (has) {
        CHECK_OK(t, pn_loader_next(&L, &p, &has));
        if (!has) break;
        n++;
        CHECK(t, p.ops_X && p.ops_Y && p.ops_X->nv == 8 && p.ops_Y->K == 3 && p.ops_X->poisson.F &&
                 !p.ops_Y->poisson.F, "bundles attached (Poisson on templates only)");
    }
    /* frame 0 of the first motion is both a template and a target: its bundle differs only by the
     * Poisson option, so every mesh is built once */
    CHECK(t, n == 20 && L.stats.ops_built == 22 && L.stats.ops_loaded == 0, "built %ld, loaded %ld",
          L.stats.ops_built, L.stats.ops_loaded);
    pn_loader_epoch(&L, 1);
    CHECK_OK(t, pn_loader_next(&L, &p, &has));
    CHECK(t, L.stats.ops_loaded == 1 && L.stats.reads == 21, "re-read from the cache: %ld loaded",
          L.stats.ops_loaded);
    pn_loader_free(&L);
    o.budget_bytes = PN_LOADER_KEEP_ALL;
    CHECK_OK(t, pn_loader_init(&L, &d, &o));
    for (has = 1; has;) CHECK_OK(t, pn_loader_next(&L, &p, &has));
    CHECK(t, L.stats.ops_loaded == 22 && L.stats.ops_built == 0, "second run: all %ld from the cache",
          L.stats.ops_loaded);
    pn_loader_free(&L);
    pn_dataset_free(&d);
}

/* ---- the command line ---------------------------------------------------------------------- */

/* Runs a shell command, returns its exit status and stdout (+ stderr when merge) in out. */
static int run(pn_test_ctx *t, const char *cmd, char *out, size_t n) {
    FILE *p = popen(cmd, "r");
    if (!CHECK(t, p != NULL, "popen %s", cmd)) return -1;
    size_t k = fread(out, 1, n - 1, p);
    out[k] = 0;
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

PN_TEST(data, cli_import_info) {
    const char *pandas = getenv("PN_PANDAS");
    if (!pandas) { pn_test_skip(t, "PN_PANDAS not set (make test sets it)"); return; }
    char src[1024], out[1024], cmd[4096];
    static char buf[1 << 16];
    snprintf(src, sizeof src, "%s", pn_test_tmp_path(t, "coma"));
    snprintf(out, sizeof out, "%s", pn_test_tmp_path(t, "out"));
    make_coma(t, src);
    snprintf(cmd, sizeof cmd, "PANDAS_QUIET=1 %s import coma %s --out %s --drop-components 0.5 "
             "--max-frames 3 --test FaceTalk-170725-00137-TA --name fixture 2>&1", pandas, src, out);
    int rc = run(t, cmd, buf, sizeof buf);
    CHECK(t, rc == 0 && strstr(buf, "2 subjects, 12 targets"), "import coma: rc %d: %s", rc, buf);
    snprintf(cmd, sizeof cmd, "%s info dataset %s --json 2>/dev/null", pandas, out);
    rc = run(t, cmd, buf, sizeof buf);
    cJSON *j = cJSON_Parse(buf);
    if (!CHECK(t, rc == 0 && j, "info dataset --json: rc %d, parses %d: %.300s", rc, j != NULL, buf)) {
        cJSON_Delete(j);
        return;
    }
    const cJSON *check = cJSON_GetObjectItem(j, "check"), *splits = cJSON_GetObjectItem(j, "splits");
    CHECK(t, check && cJSON_GetObjectItem(check, "checked")->valueint == 14 &&
             cJSON_GetArraySize(cJSON_GetObjectItem(check, "problems")) == 0, "14 files checked, no problems");
    CHECK(t, splits && cJSON_GetObjectItem(cJSON_GetObjectItem(splits, "test"), "targets")->valueint == 6 &&
             !strcmp(cJSON_GetObjectItem(j, "name")->valuestring, "fixture"), "test split, name");
    CHECK(t, cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(j, "subjects"), 0), "nv")->valueint == 14,
          "eyeballs removed: 14 vertices");
    cJSON_Delete(j);
    /* rewrite the manifest from a scan: generated splits (2 subjects: train, test) replace --test */
    snprintf(cmd, sizeof cmd, "%s info dataset %s --ignore-manifest --write-manifest --no-check "
             ">/dev/null 2>&1", pandas, out);
    CHECK(t, run(t, cmd, buf, sizeof buf) == 0, "--write-manifest");
    pn_dataset w;
    CHECK_OK(t, pn_dataset_open(&w, out, NULL));
    CHECK(t, w.from_manifest && w.n_subjects == 2 && w.subjects[0].split == PN_SPLIT_TRAIN &&
             w.subjects[1].split == PN_SPLIT_TEST && w.subjects[1].n_targets == 6, "rewritten manifest");
    pn_dataset_free(&w);
    /* break one target: reported with its file, exit 1 */
    pn_mesh m;
    coma_face(&m, 0);
    snprintf(cmd, sizeof cmd, "%s/poses/FaceTalk-170728-00140-TA_bareteeth-000003.ply", out);
    CHECK_OK(t, pn_mesh_write(&m, cmd, NULL, NULL));
    pn_mesh_free(&m);
    snprintf(cmd, sizeof cmd, "%s info dataset %s 2>/dev/null", pandas, out);
    rc = run(t, cmd, buf, sizeof buf);
    CHECK(t, rc == 1 && strstr(buf, "1 with problems") &&
             strstr(buf, "PROBLEM  poses/FaceTalk-170728-00140-TA_bareteeth-000003.ply: ") &&
             strstr(buf, "22 vertices, expected 14"), "broken target reported: rc %d\n%s", rc, buf);
    /* errors: one line naming the file, exit 1; usage errors exit 2 */
    snprintf(cmd, sizeof cmd, "%s import dfaust %s --out %s/x 2>&1", pandas, src, out);
    rc = run(t, cmd, buf, sizeof buf);
    CHECK(t, rc == 1 && !strncmp(buf, "pandas: ", 8) && strstr(buf, "neither registrations_m.hdf5"),
          "dfaust on a folder without registrations: rc %d: %s", rc, buf);
    snprintf(cmd, sizeof cmd, "%s import mano %s --out %s/x 2>&1", pandas, src, out);
    CHECK(t, run(t, cmd, buf, sizeof buf) == 2 && strstr(buf, "unknown layout 'mano'"), "usage: %s", buf);
    snprintf(cmd, sizeof cmd, "%s import coma %s 2>&1", pandas, src);
    CHECK(t, run(t, cmd, buf, sizeof buf) == 2 && strstr(buf, "--out is required"), "usage: %s", buf);
    snprintf(cmd, sizeof cmd, "%s import --help && %s info dataset --help", pandas, pandas);
    CHECK(t, run(t, cmd, buf, sizeof buf) == 0 && strstr(buf, "--drop-components") &&
             strstr(buf, "--ignore-manifest"), "help texts");
}

/* Allocation failures injected one by one through the importers, export and the loader: each
 * fails with PN_ERR_NOMEM and leaks nothing; without injection everything succeeds. */
PN_TEST(data, importers_out_of_memory) {
    char coma[1024], dfa[1024], out[1024];
    snprintf(coma, sizeof coma, "%s", pn_test_tmp_path(t, "coma"));
    snprintf(dfa, sizeof dfa, "%s", pn_test_tmp_path(t, "dfaust"));
    snprintf(out, sizeof out, "%s", pn_test_tmp_path(t, "out"));
    make_coma(t, coma);
    pn_mkdir_p(dfa);
    make_dfaust(dfa);
    int failures = 0, done = 0;
    for (long n = 1; n < 5000 && !done; n++) {
        long live = pn_alloc_live();
        pn_alloc_fail_after(n);
        pn_dataset d;
        pn_loader L;
        pn_import_coma_options co = {.max_frames = 2, .min_component_fraction = 0.5};
        pn_import_dfaust_options dopt = {.first = 4, .frames = 2};
        pn_status s = pn_import_coma_open(&d, coma, &co);
        if (s == PN_OK) {
            s = pn_dataset_export(&d, out, NULL);
            pn_dataset_free(&d);
        }
        if (s == PN_OK && (s = pn_import_dfaust_open(&d, dfa, &dopt)) == PN_OK) {
            pn_loader_options lo = {.split = PN_SPLIT_ALL, .shuffle = 1, .budget_bytes = 2000};
            if ((s = pn_loader_init(&L, &d, &lo)) == PN_OK) {
                pn_pair p;
                int has = 1;
                while (s == PN_OK && has) s = pn_loader_next(&L, &p, &has);
                pn_loader_free(&L);
            }
            pn_dataset_free(&d);
        }
        pn_alloc_fail_after(0);
        if (s == PN_OK) done = 1;
        else {
            failures++;
            if (!CHECK(t, s == PN_ERR_NOMEM, "allocation %ld: %s (%s)", n, pn_status_str(s), pn_last_error()))
                break;
        }
        if (!CHECK(t, pn_alloc_live() == live, "allocation %ld failing leaks %ld blocks", n,
                   pn_alloc_live() - live))
            break;
    }
    CHECK(t, done && failures > 50, "%d injected failures, then success", failures);
}

/* A FIFO given as the DFAUST HDF5 file is refused before HDF5 opens it (which would wait for a
 * writer forever): the read runs in a child killed after 10 s, so a hang fails the test. */
PN_TEST(data, import_dfaust_fifo_refused) {
    const char *fifo = pn_test_tmp_path(t, "reg.hdf5");
    if (!CHECK(t, mkfifo(fifo, 0600) == 0, "mkfifo %s", fifo)) return;
    pid_t pid = fork();
    if (pid == 0) {
        alarm(10);
        pn_mesh m;
        pn_status s = pn_dfaust_frame_read(&m, fifo, "50002_hips", 0);
        _exit(s == PN_ERR_IO && strstr(pn_last_error(), "not a regular file (a FIFO)") ? 0 : 1);
    }
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK(t, WIFEXITED(status) && WEXITSTATUS(status) == 0,
          "FIFO: refused with a clear error, no hang (status %d)", status);
}
