/* tests/test_data_dataset.c — reference layout scans, the subject-key rule, manifest round trip
 * and compatibility, dataset checks and every error they must name. */
#include "test_util.h"
#include "data/dataset.h"
#include "core/npy.h"
#include "core/fileio.h"
#include "mesh/mesh.h"

#include <stdio.h>
#include <string.h>

/* A small strip mesh: (n+1) x 2 vertices, 2n triangles, shifted by `off` along z. */
static void strip(pn_mesh *m, int n, double off) {
    pn_mesh_alloc(m, 2 * (n + 1), 2 * n, 0);
    for (int i = 0; i <= n; i++)
        for (int j = 0; j < 2; j++) {
            double *v = m->V + 3 * (2 * i + j);
            v[0] = i; v[1] = j; v[2] = off + 0.1 * i * j;
        }
    for (int i = 0; i < n; i++) {
        int a = 2 * i, b = 2 * i + 1, c = 2 * i + 2, e = 2 * i + 3;
        int32_t *f = m->F + 6 * i;
        f[0] = a; f[1] = c; f[2] = b; f[3] = b; f[4] = c; f[5] = e;
    }
}

static void put_mesh(pn_test_ctx *t, const char *dir, const char *rel, int n, double off) {
    char p[1024];
    snprintf(p, sizeof p, "%s/%s", dir, rel);
    char *slash = strrchr(p, '/');
    *slash = 0;
    pn_mkdir_p(p);
    *slash = '/';
    pn_mesh m;
    strip(&m, n, off);
    CHECK_OK(t, pn_mesh_write(&m, p, NULL, NULL));
    pn_mesh_free(&m);
}

static void put_text(pn_test_ctx *t, const char *dir, const char *rel, const char *text) {
    char p[1024];
    snprintf(p, sizeof p, "%s/%s", dir, rel);
    pn_test_write_file(t, p, text, strlen(text));
}

static pn_status write_i32(const char *path, const int32_t *v, int n) {
    return pn_npy_write(path, PN_NPY_INT32, v, 1, (int64_t[]){n});
}

typedef struct { const char *set; int nsub, ntarg, nseq, seq_frames; const char *tdir; } shared_case;

PN_TEST(data, shared_sets_load) {
    const shared_case cases[3] = {{"mh_hand", 4, 29, 1, 5, "poses"},
                                  {"mh_body", 4, 29, 2, 5, "poses"},
                                  {"ict_face", 4, 21, 1, 3, "expressions"}};
    for (int c = 0; c < 3; c++) {
        const char *dir = pn_test_shared_data(t, cases[c].set);
        if (!dir) return;
        char root[512];
        snprintf(root, sizeof root, "%s", dir);
        pn_dataset d;
        CHECK_OK(t, pn_dataset_open(&d, root, NULL));
        CHECK(t, d.n_subjects == cases[c].nsub, "%s: %d subjects", cases[c].set, d.n_subjects);
        CHECK(t, d.targets_dir && !strcmp(d.targets_dir, cases[c].tdir), "%s: targets dir %s",
              cases[c].set, d.targets_dir ? d.targets_dir : "(null)");
        for (int i = 0; i < d.n_subjects; i++)
            CHECK(t, d.subjects[i].n_targets == cases[c].ntarg, "%s: subject %s has %d targets",
                  cases[c].set, d.subjects[i].id, d.subjects[i].n_targets);
        int ns[4], nt[4];
        pn_dataset_counts(&d, ns, nt);
        CHECK(t, ns[0] == 2 && ns[1] == 1 && ns[2] == 1 && ns[3] == 0, "%s: generated splits %d/%d/%d",
              cases[c].set, ns[0], ns[1], ns[2]);
        CHECK(t, nt[0] == 2 * cases[c].ntarg, "%s: %d train targets", cases[c].set, nt[0]);
        CHECK(t, d.n_sequences == cases[c].nseq * cases[c].nsub, "%s: %d sequences", cases[c].set,
              d.n_sequences);
        if (d.n_sequences) {
            const pn_dataset_sequence *q = &d.sequences[0];
            CHECK(t, q->n_frames == cases[c].seq_frames && q->frames[0].target == -1 &&
                     q->frames[0].t == 0.0 && q->frames[q->n_frames - 1].t == 1.0,
                  "%s: sequence %s: %d frames", cases[c].set, q->name, q->n_frames);
            for (int k = 1; k < q->n_frames; k++)
                CHECK(t, q->frames[k].t > q->frames[k - 1].t && q->frames[k].target >= 0,
                      "%s: frames ordered by t", q->name);
        }
        if (c == 0 && d.n_sequences) {
            const pn_dataset_sequence *q = &d.sequences[0];
            CHECK(t, !strcmp(q->name, "h01-fist") && q->frames[2].t == 0.5 &&
                     !strcmp(q->frames[2].file, "poses/h01_fist-t050.ply"),
                  "mh_hand sequence %s frame 2 %s t %g", q->name, q->frames[2].file, q->frames[2].t);
        }
        pn_dataset_report r;
        CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
        /* the meshes, and the masks of masks/ (scanned without a manifest: one per subject) */
        int want = cases[c].nsub * (1 + cases[c].ntarg) + d.n_masks;
        CHECK(t, d.n_masks % cases[c].nsub == 0 && (c > 1 || d.n_masks > 0), "%s: %d scanned masks",
              cases[c].set, d.n_masks);
        CHECK(t, r.n_checked == want && r.n_ok == want && r.n_problems == 0,
              "%s: %d checked, %d ok, %d problems (first: %s)", cases[c].set, r.n_checked, r.n_ok,
              r.n_problems, r.n_problems ? r.problems[0].message : "-");
        pn_dataset_report_free(&r);
        pn_dataset_free(&d);
    }
}

PN_TEST(data, subject_prefix_rule) {
    const char *dir = pn_test_tmpdir(t);
    put_mesh(t, dir, "templates/1_rest.ply", 3, 0);
    put_mesh(t, dir, "templates/10_rest.ply", 4, 0);
    put_mesh(t, dir, "poses/1_a.ply", 3, 1);
    put_mesh(t, dir, "poses/10_b.ply", 4, 1);
    put_mesh(t, dir, "poses/10_c.ply", 4, 2);
    put_text(t, dir, "poses/README.txt", "not a mesh: ignored");
    pn_dataset d;
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    CHECK(t, d.n_subjects == 2, "%d subjects", d.n_subjects);
    if (d.n_subjects == 2) {
        const pn_dataset_subject *a = &d.subjects[0], *b = &d.subjects[1];
        CHECK(t, !strcmp(a->id, "1") && a->n_targets == 1 && !strcmp(a->targets[0].name, "1_a"),
              "subject 1: %d targets", a->n_targets);
        CHECK(t, !strcmp(b->id, "10") && b->n_targets == 2 && !strcmp(b->targets[1].path, "poses/10_c.ply"),
              "subject 10: %d targets", b->n_targets);
        CHECK(t, a->split == PN_SPLIT_TRAIN && b->split == PN_SPLIT_TEST, "2-subject splits");
    }
    pn_dataset_report r;
    CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
    CHECK(t, r.n_problems == 0 && r.n_checked == 5, "%d problems", r.n_problems);
    pn_dataset_report_free(&r);
    pn_dataset_free(&d);
    /* "2" has no template: "1" or "10" must not claim it */
    put_mesh(t, dir, "poses/2_x.ply", 3, 0);
    CHECK_FAILS(t, pn_dataset_open(&d, dir, NULL), PN_ERR_INVALID,
                "poses/2_x.ply: subject \"2\" has no template");
    /* the flat (MANO-style) layout: same rule, folders given directly */
    char tp[1024], pp[1024];
    snprintf(tp, sizeof tp, "%s/templates", dir);
    snprintf(pp, sizeof pp, "%s/poses", dir);
    CHECK_FAILS(t, pn_dataset_scan_flat(&d, tp, pp), PN_ERR_INVALID, "subject \"2\" has no template");
    put_mesh(t, dir, "templates/2_rest.ply", 3, 0);
    CHECK_OK(t, pn_dataset_scan_flat(&d, tp, pp));
    CHECK(t, d.n_subjects == 3 && d.subjects[2].n_targets == 1, "flat: %d subjects", d.n_subjects);
    CHECK(t, d.n_subjects == 3 && strstr(d.subjects[2].targets[0].path, "/poses/2_x.ply") != NULL,
          "flat paths are the given folders");
    pn_dataset_free(&d);
    /* two templates for one subject */
    put_mesh(t, dir, "templates/2_other.ply", 3, 0);
    CHECK_FAILS(t, pn_dataset_open(&d, dir, NULL), PN_ERR_INVALID, "a second template for subject \"2\"");
}

PN_TEST(data, check_reports_per_file) {
    const char *dir = pn_test_tmpdir(t);
    put_mesh(t, dir, "templates/s1_rest.ply", 3, 0);
    put_mesh(t, dir, "poses/s1_ok.ply", 3, 1);
    put_mesh(t, dir, "poses/s1_fewer.ply", 2, 1);      /* 6 vertices instead of 8 */
    /* same counts, different faces */
    pn_mesh m;
    strip(&m, 3, 0);
    int32_t tmp = m.F[4]; m.F[4] = m.F[5]; m.F[5] = tmp;
    char p[1024];
    snprintf(p, sizeof p, "%s/poses/s1_flipped.ply", dir);
    CHECK_OK(t, pn_mesh_write(&m, p, NULL, NULL));
    pn_mesh_free(&m);
    put_text(t, dir, "poses/s1_broken.ply", "ply\nformat ascii 1.0\nelement vertex 2\nend_header\n1 2\n");
    pn_dataset d;
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    pn_dataset_report r;
    CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
    CHECK(t, r.n_checked == 5 && r.n_ok == 2 && r.n_problems == 3, "%d checked, %d ok, %d problems",
          r.n_checked, r.n_ok, r.n_problems);
    const char *want_file[3] = {"poses/s1_broken.ply", "poses/s1_fewer.ply", "poses/s1_flipped.ply"};
    const char *want_msg[3] = {"s1_broken.ply", "6 vertices, expected 8", "face 1 is (1 3 2), expected (1 2 3)"};
    for (int i = 0; i < r.n_problems && i < 3; i++) {
        CHECK(t, !strcmp(r.problems[i].file, want_file[i]), "problem %d is about %s", i, r.problems[i].file);
        CHECK(t, strstr(r.problems[i].message, want_msg[i]) != NULL, "problem %d: %s", i,
              r.problems[i].message);
    }
    CHECK(t, r.n_problems >= 2 && strstr(r.problems[1].message, "templates/s1_rest.ply") != NULL,
          "names the template: %s", r.n_problems >= 2 ? r.problems[1].message : "");
    pn_dataset_report_free(&r);
    pn_dataset_free(&d);
}

PN_TEST(data, manifest_roundtrip_and_draft) {
    const char *dir = pn_test_tmpdir(t);
    put_mesh(t, dir, "templates/s01_rest.ply", 3, 0);
    put_mesh(t, dir, "poses/s01_p000.ply", 3, 1);
    put_mesh(t, dir, "poses/s01_seq0-f00.ply", 3, 2);
    put_mesh(t, dir, "templates/s02_rest.ply", 4, 0);
    put_mesh(t, dir, "poses/s02_p000.ply", 4, 1);
    int32_t lab[6] = {0, 1, 1, 2, 5, 0}, idx[2] = {1, 4};
    char p[1024];
    pn_mkdir_p(pn_test_tmp_path(t, "labels"));
    pn_mkdir_p(pn_test_tmp_path(t, "masks"));
    snprintf(p, sizeof p, "%s/labels/s01_parts.npy", dir);
    CHECK_OK(t, write_i32(p, lab, 6));
    snprintf(p, sizeof p, "%s/masks/s01_index.npy", dir);
    CHECK_OK(t, write_i32(p, idx, 2));
    /* the draft of docs/formats.md, as the synth helper writes it */
    put_text(t, dir, "dataset.json",
             "{\"format\": \"pandas-dataset\", \"version\": 1, \"name\": \"synth-hand\", \"units\": \"m\",\n"
             " \"targets_dir\": \"poses\",\n"
             " \"subjects\": [{\"id\": \"s01\", \"template\": \"templates/s01_rest.ply\",\n"
             "   \"targets\": [\"poses/s01_p000.ply\", \"poses/s01_seq0-f00.ply\"], \"labels\": \"labels/s01_parts.npy\"},\n"
             "  {\"id\": \"s02\", \"template\": \"templates/s02_rest.ply\", \"targets\": [\"poses/s02_p000.ply\"]}],\n"
             " \"splits\": {\"train\": [\"s01\"], \"val\": [], \"test\": [\"s02\"]},\n"
             " \"sequences\": [{\"name\": \"s01-seq0\", \"subject\": \"s01\",\n"
             "   \"frames\": [{\"file\": \"templates/s01_rest.ply\", \"t\": 0.0}, {\"file\": \"poses/s01_seq0-f00.ply\", \"t\": 0.1}]}],\n"
             " \"parts\": [\"palm\", \"thumb\", \"index\", \"middle\", \"ring\", \"pinky\"],\n"
             " \"masks\": {\"index\": {\"s01\": \"masks/s01_index.npy\"}},\n"
             " \"generator\": {\"seed\": 7, \"what\": [1, 2]}, \"extra_key\": 1}\n");
    pn_dataset d, e;
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    CHECK(t, d.from_manifest && d.n_subjects == 2 && d.subjects[0].n_targets == 2, "manifest read");
    CHECK(t, d.subjects[0].split == PN_SPLIT_TRAIN && d.subjects[1].split == PN_SPLIT_TEST, "splits");
    CHECK(t, d.n_sequences == 1 && d.sequences[0].n_frames == 2 && d.sequences[0].frames[1].target == 1 &&
             d.sequences[0].frames[1].t == 0.1, "sequence");
    CHECK(t, d.n_parts == 6 && d.n_masks == 1 && !strcmp(d.masks[0].subject_id, "s01"), "parts, masks");
    CHECK(t, d.generator_json && strstr(d.generator_json, "\"seed\":7"), "generator kept");
    pn_dataset_report r;
    CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
    CHECK(t, r.n_checked == 7 && r.n_problems == 0, "%d checked, %d problems (%s)", r.n_checked,
          r.n_problems, r.n_problems ? r.problems[0].message : "");
    pn_dataset_report_free(&r);
    /* round trip */
    const char *out = pn_test_tmp_path(t, "again.json");
    CHECK_OK(t, pn_manifest_write(&d, out));
    CHECK_OK(t, pn_manifest_read(&e, out));
    CHECK(t, e.n_subjects == 2 && !strcmp(e.subjects[0].labels, "labels/s01_parts.npy") &&
             e.subjects[1].split == PN_SPLIT_TEST && e.n_sequences == 1 && e.n_parts == 6 &&
             e.n_masks == 1 && !strcmp(e.name, "synth-hand") && !strcmp(e.units, "m") &&
             e.generator_json && !strcmp(e.generator_json, d.generator_json),
          "round trip");
    pn_dataset_free(&e);
    pn_dataset_free(&d);
    /* an entry pointing at nothing, a bad label, a bad mask: reported per file */
    put_text(t, dir, "dataset.json",
             "{\"subjects\": [{\"id\": \"s01\", \"template\": \"templates/s01_rest.ply\",\n"
             "  \"targets\": [\"poses/s01_gone.ply\"], \"labels\": \"labels/s01_parts.npy\"}],\n"
             " \"parts\": [\"a\", \"b\"], \"masks\": {\"m\": {\"s01\": \"masks/none.npy\"}},\n"
             " \"sequences\": [{\"name\": \"q\", \"subject\": \"s01\", \"frames\": [{\"file\": \"poses/x.ply\", \"t\": 0}]}]}");
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    CHECK_OK(t, pn_dataset_check(&d, &r, NULL));
    CHECK(t, r.n_problems == 4, "%d problems", r.n_problems);
    const char *msgs[4] = {"s01_gone.ply", "face 3 has label 2, outside [0, 2)", "masks/none.npy",
                           "sequence \"q\": frame 0 (poses/x.ply) is neither"};
    for (int i = 0; i < r.n_problems && i < 4; i++)
        CHECK(t, strstr(r.problems[i].message, msgs[i]) != NULL, "problem %d: %s", i, r.problems[i].message);
    pn_dataset_report_free(&r);
    pn_dataset_free(&d);
}

PN_TEST(data, manifest_errors) {
    pn_dataset d;
    CHECK_FAILS(t, pn_manifest_parse(&d, "m.json", "{\"subjects\": [ {\"id\": \"a\",, }]}"),
                PN_ERR_FORMAT, "m.json: line 1: malformed JSON");
    CHECK_FAILS(t, pn_manifest_parse(&d, "m.json", "{\"version\": 2, \"subjects\": []}"),
                PN_ERR_FORMAT, "version 2 is not supported");
    CHECK_FAILS(t, pn_manifest_parse(&d, "m.json", "{\"subjects\": [{\"id\": \"a\"}]}"),
                PN_ERR_FORMAT, "subjects[0]: subject \"a\" has no template");
    CHECK_FAILS(t, pn_manifest_parse(&d, "m.json",
                "{\"subjects\": [{\"id\": \"a\", \"template\": \"t/a_x.ply\"}], \"splits\": {\"train\": [\"b\"]}}"),
                PN_ERR_INVALID, "splits.train: subject \"b\" is not in \"subjects\"");
    CHECK_FAILS(t, pn_manifest_parse(&d, "m.json",
                "{\"subjects\": [{\"id\": \"a\", \"template\": \"t/a_x.ply\"}], "
                "\"splits\": {\"train\": [\"a\"], \"test\": [\"a\"]}}"),
                PN_ERR_INVALID, "subject \"a\" is in splits train and test");
    CHECK_FAILS(t, pn_manifest_parse(&d, "m.json",
                "{\"subjects\": [{\"id\": \"a\", \"template\": \"t/a_x.ply\"}, {\"id\": \"a\", \"template\": \"t/a_y.ply\"}]}"),
                PN_ERR_FORMAT, "subjects[1]: subject \"a\" listed twice");
    CHECK_FAILS(t, pn_manifest_parse(&d, "m.json",
                "{\"subjects\": [{\"id\": \"a\", \"template\": 3}]}"),
                PN_ERR_FORMAT, "subjects[0]: \"template\" must be a string");
    CHECK(t, d.subjects == NULL && d.n_subjects == 0, "zeroed after failure");
    const char *dir = pn_test_tmpdir(t);
    CHECK_FAILS(t, pn_dataset_open(&d, dir, NULL), PN_ERR_INVALID, "no templates/ folder");
    put_mesh(t, dir, "templates/a_x.ply", 2, 0);
    CHECK_FAILS(t, pn_dataset_open(&d, dir, NULL), PN_ERR_INVALID, "no targets folder");
    CHECK_FAILS(t, pn_dataset_open(&d, pn_test_tmp_path(t, "nope"), NULL), PN_ERR_IO, "not a folder");
}

/* Every allocation of open / check / manifest write+read / loader failing in turn: each attempt
 * fails cleanly (PN_ERR_NOMEM, nothing leaked), and the run without injection succeeds. */
PN_TEST(data, out_of_memory_paths) {
    const char *dir = pn_test_tmpdir(t);
    put_mesh(t, dir, "templates/a_rest.ply", 2, 0);
    put_mesh(t, dir, "templates/b_rest.ply", 2, 0);
    put_mesh(t, dir, "poses/a_x.ply", 2, 1);
    put_mesh(t, dir, "poses/a_x-t050.ply", 2, 1);
    put_mesh(t, dir, "poses/b_y.ply", 2, 1);
    char mpath[1024];
    snprintf(mpath, sizeof mpath, "%s", pn_test_tmp_path(t, "m.json"));
    int failures = 0, done = 0;
    for (long n = 1; n < 2000 && !done; n++) {
        long live = pn_alloc_live();
        pn_alloc_fail_after(n);
        pn_dataset d, e;
        pn_dataset_report r;
        pn_status s = pn_dataset_open(&d, dir, NULL);
        if (s == PN_OK) {
            s = pn_dataset_check(&d, &r, NULL);
            if (s == PN_OK) pn_dataset_report_free(&r);
            if (s == PN_OK) s = pn_manifest_write(&d, mpath);
            if (s == PN_OK && (s = pn_manifest_read(&e, mpath)) == PN_OK) pn_dataset_free(&e);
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
    CHECK(t, done && failures > 20, "%d injected failures, then success", failures);
}

/* A scan takes the splits of DIR/meta.json's "split" when it has one ("validation" = "val");
 * unrelated or non-JSON metadata leaves the generated splits; a wrong split is refused. */
PN_TEST(data, meta_json_splits) {
    const char *dir = pn_test_tmpdir(t);
    put_mesh(t, dir, "templates/a_rest.ply", 2, 0);
    put_mesh(t, dir, "templates/b_rest.ply", 2, 0);
    put_mesh(t, dir, "templates/c_rest.ply", 2, 0);
    put_mesh(t, dir, "templates/d_rest.ply", 2, 0);
    put_mesh(t, dir, "poses/a_x.ply", 2, 1);
    put_mesh(t, dir, "poses/b_x.ply", 2, 1);
    put_mesh(t, dir, "poses/c_x.ply", 2, 1);
    put_mesh(t, dir, "poses/d_x.ply", 2, 1);
    pn_dataset d;
    put_text(t, dir, "meta.json", "{\"split\": {\"train\": [\"b\", \"d\"], \"validation\": [\"a\"], "
                                  "\"test\": [\"c\"]}, \"units\": \"m\"}");
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    CHECK(t, d.splits_from_meta && d.n_subjects == 4 && d.subjects[0].split == PN_SPLIT_VAL &&
             d.subjects[1].split == PN_SPLIT_TRAIN && d.subjects[2].split == PN_SPLIT_TEST &&
             d.subjects[3].split == PN_SPLIT_TRAIN, "meta.json splits");
    pn_dataset_free(&d);
    put_text(t, dir, "meta.json", "{\"split\": {\"test\": [\"a\"]}}");   /* the rest in no split */
    CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
    CHECK(t, d.subjects[0].split == PN_SPLIT_TEST && d.subjects[1].split == PN_SPLIT_NONE,
          "unlisted subjects are in no split");
    pn_dataset_free(&d);
    const char *generated[2] = {"not json at all", "{\"units\": \"m\"}"};
    for (int i = 0; i < 2; i++) {
        put_text(t, dir, "meta.json", generated[i]);
        CHECK_OK(t, pn_dataset_open(&d, dir, NULL));
        CHECK(t, !d.splits_from_meta && d.subjects[2].split == PN_SPLIT_VAL &&
                 d.subjects[3].split == PN_SPLIT_TEST && d.subjects[0].split == PN_SPLIT_TRAIN,
              "meta.json %d: generated splits", i);
        pn_dataset_free(&d);
    }
    put_text(t, dir, "meta.json", "{\"split\": {\"train\": [\"a\", \"z\"]}}");
    CHECK_FAILS(t, pn_dataset_open(&d, dir, NULL), PN_ERR_INVALID,
                "meta.json: splits.train: subject \"z\" is not");
    put_text(t, dir, "meta.json", "{\"split\": {\"train\": [\"a\"], \"test\": [\"a\"]}}");
    CHECK_FAILS(t, pn_dataset_open(&d, dir, NULL), PN_ERR_INVALID, "is in splits train and test");
    /* the face set's recommended split (../shared/data/README.md) */
    const char *face = pn_test_shared_data(t, "ict_face_xl");
    if (!face) return;
    CHECK_OK(t, pn_dataset_open(&d, face, NULL));
    int ns[4];
    pn_dataset_counts(&d, ns, NULL);
    CHECK(t, d.splits_from_meta && ns[0] == 22 && ns[1] == 2 && ns[2] == 4 && ns[3] == 0,
          "ict_face_xl: %d / %d / %d (+%d)", ns[0], ns[1], ns[2], ns[3]);
    pn_dataset_free(&d);
}
