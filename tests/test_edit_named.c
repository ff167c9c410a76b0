/* tests/test_edit_named.c — the masks a dataset names (pn_mask_from_dataset, edit/mask.h), the
 * one lookup of `pandas mask --part/--named` and the editor's fills: on a grid with a
 * hand-written manifest whose answers are known (labels 0 left / 1 right of x = 0.5, a named
 * mask of the faces below y = 0.3), the parts and the named mask give exactly those faces; an
 * unknown part, an unknown mask, a subject without labels fail as lookups (file_error 0), a label
 * file of the wrong length as a file (file_error 1, naming it). */
#include "test_util.h"
#include "core/fileio.h"
#include "core/npy.h"
#include "data/dataset.h"
#include "edit/mask.h"
#include "geom/primitives.h"

#include <stdio.h>
#include <string.h>

/* Face t's centroid coordinate c (0 x, 1 y). */
static double centroid(const pn_mesh *X, int t, int c) {
    return (X->V[3 * X->F[3 * t] + c] + X->V[3 * X->F[3 * t + 1] + c] +
            X->V[3 * X->F[3 * t + 2] + c]) / 3;
}

/* DIR/dataset.json (subjects s1 with labels, s2 without; parts a, b; mask "low" of s1), the
 * template, DIR/labels/s1.npy (nlabels values) and DIR/masks/s1_low.npy. */
static bool write_set(pn_test_ctx *t, const char *dir, const pn_mesh *X, int nlabels) {
    char p[1400];
    static const char manifest[] =
        "{\"subjects\": [{\"id\": \"s1\", \"template\": \"templates/s1_rest.ply\", \"targets\": [],"
        " \"labels\": \"labels/s1.npy\"}, {\"id\": \"s2\", \"template\": \"templates/s1_rest.ply\","
        " \"targets\": []}], \"parts\": [\"a\", \"b\"],"
        " \"masks\": {\"low\": {\"s1\": \"masks/s1_low.npy\"}}}\n";
    const char *sub[] = {"templates", "labels", "masks"};
    for (int i = 0; i < 3; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, sub[i]);
        if (!CHECK(t, pn_mkdir_p(p) == PN_OK, "mkdir %s", p)) return false;
    }
    snprintf(p, sizeof p, "%s/dataset.json", dir);
    if (!pn_test_write_file(t, p, manifest, strlen(manifest))) return false;
    snprintf(p, sizeof p, "%s/templates/s1_rest.ply", dir);
    bool ok = pn_mesh_write(X, p, NULL, NULL) == PN_OK;
    int32_t lab[4096];
    uint8_t low[4096];
    for (int f = 0; f < X->nf; f++) {
        lab[f] = centroid(X, f, 0) > 0.5;
        low[f] = centroid(X, f, 1) < 0.3;
    }
    int64_t n[1] = {nlabels}, nf[1] = {X->nf};
    snprintf(p, sizeof p, "%s/labels/s1.npy", dir);
    ok = ok && pn_npy_write(p, PN_NPY_INT32, lab, 1, n) == PN_OK;
    snprintf(p, sizeof p, "%s/masks/s1_low.npy", dir);
    ok = ok && pn_npy_write(p, PN_NPY_UINT8, low, 1, nf) == PN_OK;
    return CHECK(t, ok, "write the set: %s", pn_last_error());
}

PN_TEST(edit_named, parts_and_named_masks_of_a_dataset) {
    pn_mesh X;
    CHECK_OK(t, pn_grid_patch(&X, 12, 12, 1.0, 1.0));
    if (X.nf > 4096) { pn_mesh_free(&X); CHECK(t, 0, "grid too large"); return; }
    const char *dir = pn_test_tmpdir(t);
    double m[4096];
    pn_dataset d;
    int fe = -1;
    if (write_set(t, dir, &X, X.nf) && CHECK(t, pn_dataset_open(&d, dir, NULL) == PN_OK, "open: %s",
                                             pn_last_error())) {
        int want_b = 0, got_b = 0, bad = 0;
        CHECK_OK(t, pn_mask_from_dataset(&d, 0, "b", 1, &X, m, &fe));
        for (int f = 0; f < X.nf; f++) {
            want_b += centroid(&X, f, 0) > 0.5;
            got_b += m[f] == 1;
            bad += m[f] != (centroid(&X, f, 0) > 0.5);
        }
        CHECK(t, bad == 0 && got_b == want_b && want_b > 0 && fe == 0, "part b: %d faces wrong",
              bad);
        CHECK_OK(t, pn_mask_from_dataset(&d, 0, "low", 0, &X, m, NULL));
        bad = 0;
        for (int f = 0; f < X.nf; f++) bad += m[f] != (centroid(&X, f, 1) < 0.3);
        CHECK(t, bad == 0, "named mask low: %d faces wrong", bad);
        CHECK_FAILS(t, pn_mask_from_dataset(&d, 0, "c", 1, &X, m, &fe), PN_ERR_INVALID,
                    "no part named 'c'");
        CHECK(t, fe == 0, "an unknown part is a lookup error");
        CHECK_FAILS(t, pn_mask_from_dataset(&d, 0, "high", 0, &X, m, &fe), PN_ERR_INVALID,
                    "no mask 'high' for subject s1");
        CHECK(t, fe == 0, "an unknown mask is a lookup error");
        CHECK_FAILS(t, pn_mask_from_dataset(&d, 1, "a", 1, &X, m, &fe), PN_ERR_INVALID,
                    "subject s2 has no part labels");
        CHECK_FAILS(t, pn_mask_from_dataset(&d, 1, "low", 0, &X, m, &fe), PN_ERR_INVALID,
                    "no mask 'low' for subject s2");
        pn_dataset_free(&d);
    }
    /* a label file of another length: the file's error, naming it */
    if (write_set(t, dir, &X, X.nf - 1) && CHECK(t, pn_dataset_open(&d, dir, NULL) == PN_OK,
                                                 "open: %s", pn_last_error())) {
        CHECK_FAILS(t, pn_mask_from_dataset(&d, 0, "a", 1, &X, m, &fe), PN_ERR_INVALID,
                    "labels/s1.npy: ");
        CHECK(t, fe == 1 && strstr(pn_last_error(), "the mesh has"), "fe %d: %s", fe,
              pn_last_error());
        pn_dataset_free(&d);
    }
    pn_mesh_free(&X);
}
