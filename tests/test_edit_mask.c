/* tests/test_edit_mask.c — masks (edit/mask.h) and the locality report (edit/locality.h) on
 * meshes where the answers are known: a flat grid (edge distances, discs, spheres, vertex rules),
 * every file form (.npy indices / flags / weights / per-vertex, .txt, painted PLY) with its
 * errors, set operations, soft masks (range, plateau, monotone across the border), and locality
 * numbers of displacement fields constructed by hand. */
#include "test_util.h"
#include "core/fileio.h"
#include "core/npy.h"
#include "edit/locality.h"
#include "edit/mask.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* n x n vertex grid of spacing h in the xy-plane, two triangles per cell (2 (n-1)^2 faces). */
static pn_status grid(pn_mesh *m, int n, double h) {
    pn_status s = pn_mesh_alloc(m, n * n, 2 * (n - 1) * (n - 1), 0);
    if (s != PN_OK) return s;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++) {
            m->V[3 * (j * n + i)] = i * h;
            m->V[3 * (j * n + i) + 1] = j * h;
        }
    int f = 0;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
            int32_t *q = m->F + 3 * f++;
            q[0] = a; q[1] = b; q[2] = d;
            q = m->F + 3 * f++;
            q[0] = a; q[1] = d; q[2] = c;
        }
    return PN_OK;
}

/* Faces whose centroid has x < x0. */
static void left_of(const pn_mesh *X, double x0, double *m) {
    for (int t = 0; t < X->nf; t++) {
        double cx = 0;
        for (int c = 0; c < 3; c++) cx += X->V[3 * X->F[3 * t + c]] / 3;
        m[t] = cx < x0;
    }
}

PN_TEST(edit_mask, distances_discs_spheres_rules) {
    pn_mesh X;
    CHECK_OK(t, grid(&X, 11, 0.1));
    double *d = pn_malloc_array((size_t)X.nv, sizeof *d), *m = pn_malloc_array((size_t)X.nf, 8);
    uint8_t *src = pn_calloc((size_t)X.nv, 1);
    src[0] = 1;
    CHECK_OK(t, pn_edit_edge_distances(&X, src, d));
    /* edges: axis steps 0.1 and one diagonal per cell (0.1 sqrt 2): the graph distance from the
     * corner to (i, j) is 0.1 (sqrt2 min(i,j) + |i - j|) */
    for (int j = 0; j < 11; j++)
        for (int i = 0; i < 11; i++) {
            double want = 0.1 * (sqrt(2.0) * (i < j ? i : j) + abs(i - j));
            CHECK(t, fabs(d[j * 11 + i] - want) < 1e-12, "d(%d,%d) = %g, want %g", i, j,
                  d[j * 11 + i], want);
        }
    /* a disc of radius 0.15 around the centre selects the 4-neighbours + 2 diagonal neighbours */
    CHECK_OK(t, pn_mask_geodesic_disc(&X, 60, 0.15, PN_MASK_ALL, m));
    CHECK(t, pn_mask_count(m, X.nf) == 6, "disc (all rule): %d faces, want the 6 around v60",
          pn_mask_count(m, X.nf));
    CHECK_OK(t, pn_mask_geodesic_disc(&X, 60, 0.15, PN_MASK_ANY, m));
    CHECK(t, pn_mask_count(m, X.nf) > 6, "any rule selects more (%d)", pn_mask_count(m, X.nf));
    CHECK_FAILS(t, pn_mask_geodesic_disc(&X, 999, 0.1, PN_MASK_ALL, m), PN_ERR_INVALID, "999");
    /* sphere of radius 0.55 around the corner, majority rule: exactly the faces with >= 2 inside */
    const double c[3] = {0, 0, 0};
    CHECK_OK(t, pn_mask_sphere(&X, c, 0.55, PN_MASK_MAJORITY, m));
    int want = 0;
    for (int f = 0; f < X.nf; f++) {
        int k = 0;
        for (int q = 0; q < 3; q++) {
            const double *p = X.V + 3 * X.F[3 * f + q];
            k += p[0] * p[0] + p[1] * p[1] <= 0.55 * 0.55;
        }
        want += k >= 2;
        CHECK(t, m[f] == (k >= 2), "face %d: %g with %d vertices inside", f, m[f], k);
    }
    CHECK(t, want > 0, "the sphere selects faces");
    pn_free(d); pn_free(m); pn_free(src);
    pn_mesh_free(&X);
}

PN_TEST(edit_mask, files_and_errors) {
    pn_mesh X;
    CHECK_OK(t, grid(&X, 6, 0.1));   /* 36 vertices, 50 faces */
    double *m = pn_malloc_array((size_t)X.nf, sizeof *m), *w = pn_malloc_array((size_t)X.nf, 8);
    char p_idx[1700], p_flags[1700], p_w[1700], p_txt[1700], p_v[1700], p_ply[1700], p_bad[1700];
    snprintf(p_idx, sizeof p_idx, "%s", pn_test_tmp_path(t, "idx.npy"));
    snprintf(p_flags, sizeof p_flags, "%s", pn_test_tmp_path(t, "flags.npy"));
    snprintf(p_w, sizeof p_w, "%s", pn_test_tmp_path(t, "w.npy"));
    snprintf(p_txt, sizeof p_txt, "%s", pn_test_tmp_path(t, "idx.txt"));
    snprintf(p_v, sizeof p_v, "%s", pn_test_tmp_path(t, "v.npy"));
    snprintf(p_ply, sizeof p_ply, "%s", pn_test_tmp_path(t, "paint.ply"));
    snprintf(p_bad, sizeof p_bad, "%s", pn_test_tmp_path(t, "bad.npy"));
    left_of(&X, 0.2, m);   /* the first two columns of cells */
    int n = pn_mask_count(m, X.nf);
    CHECK(t, n == 20, "left_of selects %d faces", n);
    /* index list and flags round trip */
    CHECK_OK(t, pn_mask_write(p_idx, m, X.nf, 0));
    CHECK_OK(t, pn_mask_write(p_flags, m, X.nf, 1));
    pn_npy a;
    CHECK_OK(t, pn_npy_read(&a, p_idx, PN_NPY_AS_STORED));
    CHECK(t, a.dtype == PN_NPY_INT64 && a.n == n, "index list: dtype %s, %lld entries",
          pn_npy_dtype_name(a.dtype), (long long)a.n);
    pn_npy_free(&a);
    CHECK_OK(t, pn_mask_read(p_idx, &X, 0, PN_MASK_ALL, NULL, 0, w));
    check_close(t, "index list", w, m, X.nf, 0, 0);
    CHECK_OK(t, pn_mask_read(p_flags, &X, 0, PN_MASK_ALL, NULL, 0, w));
    check_close(t, "flags", w, m, X.nf, 0, 0);
    /* weights */
    for (int f = 0; f < X.nf; f++) m[f] = 0.02 * f;
    CHECK_OK(t, pn_mask_write(p_w, m, X.nf, 0));
    CHECK_OK(t, pn_mask_read(p_w, &X, 0, PN_MASK_ALL, NULL, 0, w));
    check_close(t, "weights", w, m, X.nf, 0, 0);
    /* text list with comments and commas */
    const char txt[] = "# faces\n3, 4 5\n  7 # seven\n";
    CHECK(t, pn_test_write_file(t, p_txt, txt, strlen(txt)), "write txt");
    CHECK_OK(t, pn_mask_read(p_txt, &X, 0, PN_MASK_ALL, NULL, 0, w));
    CHECK(t, pn_mask_count(w, X.nf) == 4 && w[3] == 1 && w[4] == 1 && w[5] == 1 && w[7] == 1,
          "text list read %d faces", pn_mask_count(w, X.nf));
    /* vertex mask: vertices with x < 0.15 (columns 0, 1); the all rule keeps the first column of
     * cells (10 faces) */
    double vm[36];
    for (int v = 0; v < 36; v++) vm[v] = X.V[3 * v] < 0.15;
    int64_t shape[1] = {36};
    CHECK_OK(t, pn_npy_write(p_v, PN_NPY_FLOAT64, vm, 1, shape));
    CHECK_OK(t, pn_mask_read(p_v, &X, 1, PN_MASK_ALL, NULL, 0, w));
    CHECK(t, pn_mask_count(w, X.nf) == 10, "vertex mask, all rule: %d faces",
          pn_mask_count(w, X.nf));
    CHECK_FAILS(t, pn_mask_read(p_v, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "pass vertex_mask");
    /* painted PLY: same vertices in red on grey */
    pn_mesh P;
    CHECK_OK(t, pn_mesh_copy(&P, &X));
    uint8_t *col = pn_malloc_array(36 * 3, 1);
    for (int v = 0; v < 36; v++) {
        uint8_t r = vm[v] ? 250 : 128, g = vm[v] ? 10 : 128;
        col[3 * v] = r; col[3 * v + 1] = g; col[3 * v + 2] = g;
    }
    CHECK_OK(t, pn_mesh_write(&P, p_ply, col, NULL));
    double *w2 = pn_malloc_array((size_t)X.nf, 8);
    CHECK_OK(t, pn_mask_read(p_ply, &X, 0, PN_MASK_ALL, NULL, 16, w2));
    check_close(t, "painted (not the majority colour)", w2, w, X.nf, 0, 0);
    const uint8_t red[3] = {255, 0, 0};
    CHECK_OK(t, pn_mask_read(p_ply, &X, 0, PN_MASK_ALL, red, 16, w2));
    check_close(t, "painted (red within 16)", w2, w, X.nf, 0, 0);
    /* errors: out-of-range index, weights outside [0, 1], empty, wrong mesh */
    double badv[3] = {1, 2, 50};
    shape[0] = 3;
    CHECK_OK(t, pn_npy_write(p_bad, PN_NPY_FLOAT64, badv, 1, shape));
    CHECK_FAILS(t, pn_mask_read(p_bad, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "face index 50 out of range [0, 50)");
    badv[2] = 2.5;
    CHECK_OK(t, pn_npy_write(p_bad, PN_NPY_FLOAT64, badv, 1, shape));
    CHECK_FAILS(t, pn_mask_read(p_bad, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "3 weights, but the mesh has 50 faces");
    for (int f = 0; f < X.nf; f++) m[f] = 2;   /* float per face, out of range */
    shape[0] = X.nf;
    CHECK_OK(t, pn_npy_write(p_bad, PN_NPY_FLOAT64, m, 1, shape));
    CHECK_FAILS(t, pn_mask_read(p_bad, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "face 0 has weight 2, outside [0, 1]");
    for (int f = 0; f < X.nf; f++) w[f] = 0;
    CHECK_FAILS(t, pn_mask_check(w, X.nf, "m.npy", 0), PN_ERR_INVALID, "m.npy selects no face");
    w[3] = 1.5;
    CHECK_FAILS(t, pn_mask_check(w, X.nf, "m.npy", 0), PN_ERR_INVALID, "face 3 has weight 1.5");
    pn_mesh Q;
    CHECK_OK(t, grid(&Q, 5, 0.1));
    CHECK_FAILS(t, pn_mask_read(p_ply, &Q, 0, PN_MASK_ALL, NULL, 16, w), PN_ERR_INVALID,
                "36 vertices, the source 25");
    CHECK_FAILS(t, pn_mask_read(p_w, &Q, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID, "");
    pn_mesh_free(&Q);
    pn_mesh_free(&P);
    pn_free(col); pn_free(w2); pn_free(m); pn_free(w);
    pn_mesh_free(&X);
}

PN_TEST(edit_mask, set_operations_and_soft) {
    pn_mesh X;
    CHECK_OK(t, grid(&X, 41, 0.025));   /* 1 x 1 square, 3200 faces */
    int nf = X.nf;
    double *a = pn_malloc_array((size_t)nf, 8), *b = pn_malloc_array((size_t)nf, 8);
    double *u = pn_malloc_array((size_t)nf, 8), *s = pn_malloc_array((size_t)nf, 8);
    left_of(&X, 0.5, a);
    left_of(&X, 0.25, b);
    pn_mask_difference(a, b, nf, u);                     /* 0.25 < x < 0.5 */
    pn_mask_union(u, b, nf, s);                          /* = a */
    check_close(t, "(a - b) | b = a", s, a, nf, 0, 0);
    pn_mask_intersection(a, b, nf, s);                   /* = b */
    check_close(t, "a & b = b", s, b, nf, 0, 0);
    pn_mask_complement(a, nf, s);
    for (int f = 0; f < nf; f++) CHECK(t, s[f] + a[f] == 1, "complement at %d", f);
    /* soft mask of width 0.2 across the line x = 0.5 */
    CHECK_OK(t, pn_mask_soften(&X, a, 0.2, s));
    CHECK_OK(t, pn_mask_check(s, nf, "soft", 0));
    CHECK(t, !pn_mask_is_binary(s, nf), "the soft mask has fractional weights");
    double prof[40] = {0};
    int cnt[40] = {0};
    for (int f = 0; f < nf; f++) {
        double cx = 0;
        for (int c = 0; c < 3; c++) cx += X.V[3 * X.F[3 * f + c]] / 3;
        int k = (int)(cx / 0.025);
        prof[k] += s[f];
        cnt[k]++;
    }
    for (int k = 0; k < 40; k++) prof[k] /= cnt[k];
    for (int k = 1; k < 40; k++)
        CHECK(t, prof[k] <= prof[k - 1] + 1e-9, "column profile not monotone at %d: %g > %g", k,
              prof[k], prof[k - 1]);
    CHECK(t, prof[0] > 0.97 && prof[39] < 0.03, "plateaus: %g at x=0, %g at x=1", prof[0],
          prof[39]);
    CHECK(t, prof[19] > 0.3 && prof[19] < 0.7 && prof[20] > 0.3 && prof[20] < 0.7,
          "border columns %g, %g should be near 0.5", prof[19], prof[20]);
    /* the transition spans about the width: 0.85 .. 0.15 between x = 0.5 -/+ 0.1 (+/- one bin) */
    CHECK(t, prof[15] > 0.7 && prof[24] < 0.3, "at x = 0.4: %g, at x = 0.6: %g", prof[15],
          prof[24]);
    CHECK(t, prof[12] > 0.85 && prof[27] < 0.15, "at x = 0.3: %g, at x = 0.7: %g", prof[12],
          prof[27]);
    pn_free(a); pn_free(b); pn_free(u); pn_free(s);
    pn_mesh_free(&X);
}

PN_TEST(edit_mask, locality_of_known_fields) {
    pn_mesh X;
    CHECK_OK(t, grid(&X, 21, 0.05));
    int nv = X.nv, nf = X.nf;
    double *reg = pn_malloc_array((size_t)nf, 8), *V = pn_malloc_array((size_t)nv * 3, 8);
    left_of(&X, 0.5, reg);
    pn_edit_locality L;
    /* a translation of everything: displacement 0.3 everywhere, no normal change */
    for (int v = 0; v < nv; v++)
        for (int k = 0; k < 3; k++) V[3 * v + k] = X.V[3 * v + k] + (k == 2 ? 0.3 : 0);
    CHECK_OK(t, pn_edit_locality_compute(&X, V, NULL, reg, 0.1, 4, &L));
    CHECK(t, fabs(L.mean_in - 0.3) < 1e-12 && fabs(L.mean_out - 0.3) < 1e-12 &&
          fabs(L.ratio_out_in - 1) < 1e-12, "translation: in %g out %g", L.mean_in, L.mean_out);
    CHECK(t, L.jump_border_deg < 1e-6 && L.n_border_edges == 20, "translation: jump %g on %d edges",
          L.jump_border_deg, L.n_border_edges);
    /* lift only the strictly inside vertices (x < 0.5) by 0.1: outside and border stay */
    for (int v = 0; v < nv; v++) {
        V[3 * v] = X.V[3 * v]; V[3 * v + 1] = X.V[3 * v + 1];
        V[3 * v + 2] = X.V[3 * v] < 0.5 - 1e-9 ? 0.1 : 0;
    }
    CHECK_OK(t, pn_edit_locality_compute(&X, V, NULL, reg, 0.1, 4, &L));
    CHECK(t, L.n_in == 210 && L.n_border == 21 && L.n_out == 210, "vertices %d / %d / %d", L.n_in,
          L.n_border, L.n_out);
    CHECK(t, fabs(L.mean_in - 0.1) < 1e-12 && L.mean_out == 0 && L.ratio_out_in == 0,
          "inside-only: in %g out %g", L.mean_in, L.mean_out);
    /* bins: [-0.1, 0) holds the first inside column (d = 0.05) = 0.1, [0, 0.1) border + outside 0 */
    CHECK(t, fabs(L.bin_mean[3] - 0.1) < 1e-12 && L.bin_mean[4] == 0, "bins %g %g", L.bin_mean[3],
          L.bin_mean[4]);
    /* a step of 0.1 over one edge of 0.05 tilts the border-adjacent inside faces by atan(2) */
    CHECK(t, L.jump_border_deg > 1 && L.jump_outside_deg == 0, "jump at border %g, outside %g",
          L.jump_border_deg, L.jump_outside_deg);
    /* against a reference: itself gives zero errors, X gives the displacement and the jump */
    pn_edit_locality R;
    CHECK_OK(t, pn_edit_locality_compute(&X, V, V, reg, 0.1, 4, &R));
    CHECK(t, R.has_ref && R.err_in == 0 && R.err_out == 0 && R.angle_err_border_deg == 0,
          "self reference: errors %g %g %g", R.err_in, R.err_out, R.angle_err_border_deg);
    CHECK_OK(t, pn_edit_locality_compute(&X, V, X.V, reg, 0.1, 4, &R));
    CHECK(t, fabs(R.err_in - 0.1) < 1e-12 && fabs(R.angle_err_border_deg - L.jump_border_deg) < 1e-9
          && R.ref_jump_border_deg == 0, "X as reference: err_in %g, angle error %g vs jump %g",
          R.err_in, R.angle_err_border_deg, L.jump_border_deg);
    for (int f = 0; f < nf; f++) reg[f] = 0;
    CHECK_FAILS(t, pn_edit_locality_compute(&X, V, NULL, reg, 0.1, 4, &L), PN_ERR_INVALID, "no border");
    pn_free(reg); pn_free(V);
    pn_mesh_free(&X);
}

/* The mask-file rules of docs/formats.md "Face masks" (issue 17): wrong-size flag masks, bool
 * arrays, duplicate indices and per-vertex arrays are errors that name the file and the counts;
 * (n, 1) / (1, n) arrays, files without extension (chosen by content) and painted OBJ files are
 * read. */
PN_TEST(edit_mask, file_rules) {
    pn_mesh X;
    CHECK_OK(t, grid(&X, 6, 0.1));   /* 36 vertices, 50 faces */
    const int nf = X.nf;
    double *m = pn_malloc_array((size_t)nf, 8), *w = pn_malloc_array((size_t)nf, 8);
    uint8_t u[64] = {0};
    char p[1700];
    left_of(&X, 0.2, m);
    for (int f = 0; f < nf; f++) u[f] = (uint8_t)m[f];
    /* a 0/1 uint8 array of 55 entries on a 50-face mesh: not the index list {0, 1} */
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "long.npy"));
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, u, 1, (int64_t[]){55}));
    CHECK_FAILS(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "long.npy: a 0/1 mask of 55 entries, but the mesh has 50 faces");
    /* bool arrays: only one per face */
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "bool.npy"));
    CHECK_OK(t, pn_npy_write(p, PN_NPY_BOOL, u, 1, (int64_t[]){49}));
    CHECK_FAILS(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "a bool mask of 49 entries, but the mesh has 50 faces");
    CHECK_OK(t, pn_npy_write(p, PN_NPY_BOOL, u, 1, (int64_t[]){50}));
    CHECK_OK(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w));
    check_close(t, "bool flags", w, m, nf, 0, 0);
    /* a per-vertex 0/1 array without --vertex-mask names the option */
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "vert.npy"));
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, u, 1, (int64_t[]){36}));
    CHECK_FAILS(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "one entry per vertex (36): pass vertex_mask");
    /* duplicate indices (npy and text) */
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "dup.npy"));
    const int64_t dup[4] = {7, 3, 9, 3};
    CHECK_OK(t, pn_npy_write(p, PN_NPY_INT64, dup, 1, (int64_t[]){4}));
    CHECK_FAILS(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "dup.npy: element 3: face index 3 listed twice");
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "dup.txt"));
    CHECK(t, pn_test_write_file(t, p, "4 5 4\n", 6), "write dup.txt");
    CHECK_FAILS(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "face index 4 listed twice");
    /* (n, 1) and (1, n) are 1-D; (2, n) is not */
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "col.npy"));
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, u, 2, (int64_t[]){50, 1}));
    CHECK_OK(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w));
    check_close(t, "(n, 1)", w, m, nf, 0, 0);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, u, 2, (int64_t[]){1, 50}));
    CHECK_OK(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w));
    check_close(t, "(1, n)", w, m, nf, 0, 0);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, u, 2, (int64_t[]){2, 25}));
    CHECK_FAILS(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w), PN_ERR_INVALID,
                "shape (2, 25)");
    /* file type by content: .npy and a text list without extension */
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "mask_no_ext"));
    CHECK_OK(t, pn_mask_write(p, m, nf, 0));
    CHECK_OK(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w));
    check_close(t, ".npy without extension", w, m, nf, 0, 0);
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "list.dat"));
    CHECK(t, pn_test_write_file(t, p, "# two\n1,2\n", 10), "write list.dat");
    CHECK_OK(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, NULL, 0, w));
    CHECK(t, pn_mask_count(w, nf) == 2 && w[1] == 1 && w[2] == 1, "text list.dat: %d faces",
          pn_mask_count(w, nf));
    /* a painted OBJ (written with its colours as v x y z r g b), read without extension */
    uint8_t col[36 * 3];
    for (int v = 0; v < 36; v++) {
        int on = X.V[3 * v] < 0.15;
        col[3 * v] = on ? 255 : 120; col[3 * v + 1] = on ? 0 : 120; col[3 * v + 2] = on ? 0 : 120;
    }
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "paint.obj"));
    CHECK_OK(t, pn_mesh_write(&X, p, col, NULL));
    pn_mesh P;
    if (CHECK(t, pn_mesh_read(&P, p) == PN_OK, "read back %s", p)) {
        CHECK(t, P.vcolor && !memcmp(P.vcolor, col, sizeof col), "OBJ keeps the vertex colours");
        pn_mesh_free(&P);
    }
    unsigned char *bytes = NULL;
    size_t nb = 0;
    CHECK_OK(t, pn_read_file(p, 1 << 20, &bytes, &nb));
    snprintf(p, sizeof p, "%s", pn_test_tmp_path(t, "painted"));
    CHECK(t, pn_test_write_file(t, p, bytes, nb), "write painted");
    pn_free(bytes);
    const uint8_t red[3] = {255, 0, 0};
    CHECK_OK(t, pn_mask_read(p, &X, 0, PN_MASK_ALL, red, 16, w));
    CHECK(t, pn_mask_count(w, nf) == 10, "painted OBJ, all rule: %d faces (want 10)",
          pn_mask_count(w, nf));
    pn_free(m);
    pn_free(w);
    pn_mesh_free(&X);
}
