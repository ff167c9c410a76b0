/* tests/test_edit_frame.c — the parent frame of masked edits (edit/frame.h) and the 3x3 rotations
 * under it (linalg/rot3.h): the polar rotation against its defining properties, rotation powers,
 * mask parts and bands on a grid, the removal of a known parent rotation (with a band partly
 * covered by a neighbouring part that turns elsewhere), the world frame as the paper's decode bit
 * for bit, and on the shipped body model a held-out arm edit against its part-only ground truth. */
#include "test_util.h"
#include "edit/frame.h"
#include "edit/session.h"
#include "geom/primitives.h"
#include "linalg/rot3.h"
#include "model/metrics.h"

#include <math.h>
#include <string.h>
#include <unistd.h>

static void mat_mul(const double *A, const double *B, double *C) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double v = 0;
            for (int k = 0; k < 3; k++) v += A[3 * i + k] * B[3 * k + j];
            C[3 * i + j] = v;
        }
}

static void rotation_about(const double axis[3], double angle, double R[9]) {
    double n = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    double a[3] = {axis[0] / n, axis[1] / n, axis[2] / n}, c = cos(angle), s = sin(angle);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) R[3 * i + j] = (i == j ? c : 0) + (1 - c) * a[i] * a[j];
    R[1] -= s * a[2];
    R[2] += s * a[1];
    R[3] += s * a[2];
    R[5] -= s * a[0];
    R[6] -= s * a[1];
    R[7] += s * a[0];
}

static double max_abs_diff(const double *A, const double *B, int n) {
    double m = 0;
    for (int k = 0; k < n; k++) m = fmax(m, fabs(A[k] - B[k]));
    return m;
}

/* R is a proper rotation and R^T A is symmetric positive semi-definite: the polar factor. */
static void check_polar(pn_test_ctx *t, const char *what, const double A[9], const double R[9]) {
    double Rt[9], RtR[9], H[9], I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) Rt[3 * i + j] = R[3 * j + i];
    mat_mul(Rt, R, RtR);
    mat_mul(Rt, A, H);
    double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                 R[2] * (R[3] * R[7] - R[4] * R[6]);
    double asym = fmax(fabs(H[1] - H[3]), fmax(fabs(H[2] - H[6]), fabs(H[5] - H[7])));
    CHECK(t, max_abs_diff(RtR, I, 9) < 1e-12, "%s: R^T R - I = %.2e", what,
          max_abs_diff(RtR, I, 9));
    CHECK(t, fabs(det - 1) < 1e-12, "%s: det R = %.15f", what, det);
    CHECK(t, asym < 1e-12, "%s: R^T A not symmetric (%.2e)", what, asym);
}

PN_TEST(linalg, rot3_polar_and_power) {
    pn_rng rng;
    pn_rng_init(&rng, 11);
    for (int trial = 0; trial < 200; trial++) {
        double A[9], R[9];
        for (int k = 0; k < 9; k++) A[k] = pn_rng_normal(&rng);
        if (trial % 2 == 0) { /* near a rotation, det > 0: the Newton route */
            double ax[3] = {pn_rng_normal(&rng), pn_rng_normal(&rng), pn_rng_normal(&rng)}, Q[9];
            rotation_about(ax, 3.0 * pn_rng_uniform(&rng), Q);
            for (int k = 0; k < 9; k++) A[k] = Q[k] + 0.2 * A[k];
        }
        CHECK_OK(t, pn_rot3_polar(A, R));
        char what[32];
        snprintf(what, sizeof what, "trial %d", trial);
        /* det(A) < 0 (half of the generic trials) has no orthogonal factor with det 1 that makes
         * R^T A symmetric PSD; only the rotation properties apply there */
        double d = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
                   A[2] * (A[3] * A[7] - A[4] * A[6]);
        if (d > 0) check_polar(t, what, A, R);
        double RtR[9], Rt[9], I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) Rt[3 * i + j] = R[3 * j + i];
        mat_mul(Rt, R, RtR);
        CHECK(t, max_abs_diff(RtR, I, 9) < 1e-12, "%s: orthonormal", what);
    }
    /* a rotation is its own polar factor; the zero matrix and NaN */
    double ax[3] = {1, 2, -0.5}, R[9], P[9], Z[9] = {0};
    rotation_about(ax, 2.0, R);
    CHECK_OK(t, pn_rot3_polar(R, P));
    CHECK(t, max_abs_diff(R, P, 9) < 1e-14, "polar(R) = R (%.2e)", max_abs_diff(R, P, 9));
    CHECK_OK(t, pn_rot3_polar(Z, P));
    Z[4] = NAN;
    CHECK_FAILS(t, pn_rot3_polar(Z, P), PN_ERR_NUMERIC, "non-finite");
    /* powers: R^0.5 R^0.5 = R, R^0 = I, R^1 = R, R^s about the same axis by s times the angle,
     * including angles near pi */
    const double angles[] = {0.3, 1.7, 3.1, 3.14159};
    for (int a = 0; a < 4; a++) {
        double Rh[9], RR[9], R1[9], R0[9], Rs[9], want[9], I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        rotation_about(ax, angles[a], R);
        pn_rot3_power(R, 0.5, Rh);
        mat_mul(Rh, Rh, RR);
        pn_rot3_power(R, 1.0, R1);
        pn_rot3_power(R, 0.0, R0);
        pn_rot3_power(R, 0.3, Rs);
        rotation_about(ax, 0.3 * angles[a], want);
        CHECK(t, max_abs_diff(RR, R, 9) < 1e-9, "angle %.5f: (R^.5)^2 - R = %.2e", angles[a],
              max_abs_diff(RR, R, 9));
        CHECK(t, max_abs_diff(R1, R, 9) < 1e-9, "angle %.5f: R^1", angles[a]);
        CHECK(t, max_abs_diff(R0, I, 9) == 0, "angle %.5f: R^0", angles[a]);
        CHECK(t, max_abs_diff(Rs, want, 9) < 1e-9, "angle %.5f: R^0.3 - rot(0.3 angle) = %.2e",
              angles[a], max_abs_diff(Rs, want, 9));
    }
}

/* A 20 x 12 grid; mask: two blocks of columns (2 parts) with a soft mask's tail of 1e-4 on every
 * other face (below PN_FRAME_MASK_MIN: not a part, usable as band), plus a third block as another
 * mask's region (taken). */
static void grid_masks(const pn_mesh *X, double *m, double *taken) {
    for (int t = 0; t < X->nf; t++) {
        double cx = 0;
        for (int k = 0; k < 3; k++) cx += X->V[3 * X->F[3 * t + k]] / 3;
        m[t] = (cx < 3) || (cx > 16) ? 1.0 : 1e-4;
        taken[t] = m[t] + ((cx > 9 && cx < 11) ? 1.0 : 0.0);
    }
}

PN_TEST(edit, frame_parts_and_bands) {
    pn_mesh X;
    CHECK_OK(t, pn_grid_patch(&X, 21, 13, 20, 12));
    double *m = pn_malloc_array((size_t)X.nf, sizeof *m),
           *taken = pn_malloc_array((size_t)X.nf, sizeof *taken);
    grid_masks(&X, m, taken);
    pn_frame_parts p, q;
    CHECK_OK(t, pn_frame_parts_build(&X, m, NULL, &p));
    CHECK_OK(t, pn_frame_parts_build(&X, m, taken, &q));
    CHECK(t, p.n == 2, "two parts, got %d", p.n);
    for (int f = 0; f < X.nf; f++)
        CHECK(t, (p.part[f] >= 0) == (m[f] > PN_FRAME_MASK_MIN), "face %d: part %d, mask %g", f,
              p.part[f], m[f]);
    for (int c = 0; c < p.n; c++) {
        int n = p.band_at[c + 1] - p.band_at[c];
        CHECK(t, n > 0, "part %d has a band", c);
        for (int k = p.band_at[c]; k < p.band_at[c + 1]; k++) {
            int f = p.band[k];
            double cx = 0;
            for (int j = 0; j < 3; j++) cx += X.V[3 * X.F[3 * f + j]] / 3;
            CHECK(t, m[f] <= PN_FRAME_MASK_MIN, "band face %d is unmasked", f);
            /* rings 2..8 of a 1-unit grid: between 1 and 9 columns from the part */
            double d = c == 0 ? cx - 3 : 16 - cx;
            CHECK(t, d > 0.3 && d < 9, "part %d band face %d at distance %.2f", c, f, d);
        }
    }
    for (int k = 0; k < q.band_at[q.n]; k++)
        CHECK(t, taken[q.band[k]] <= PN_FRAME_MASK_MIN, "band face %d avoids the other mask",
              q.band[k]);
    CHECK(t, q.band_at[q.n] < p.band_at[p.n], "the taken block removes band faces (%d vs %d)",
          q.band_at[q.n], p.band_at[p.n]);
    pn_frame_parts_free(&p);
    pn_frame_parts_free(&q);
    pn_frame_parts_free(&q); /* idempotent */
    pn_free(m);
    pn_free(taken);
    pn_mesh_free(&X);
}

PN_TEST(edit, parent_frame_removes_the_parent_rotation) {
    pn_mesh X;
    CHECK_OK(t, pn_grid_patch(&X, 21, 13, 20, 12));
    const int nf = X.nf;
    double *m = pn_malloc_array((size_t)nf, sizeof *m),
           *taken = pn_malloc_array((size_t)nf, sizeof *taken);
    double *J = pn_malloc_array((size_t)nf * 9, sizeof *J),
           *Jf = pn_malloc_array((size_t)nf * 9, sizeof *Jf);
    double *area = pn_malloc_array((size_t)nf, sizeof *area);
    grid_masks(&X, m, taken);
    for (int f = 0; f < nf; f++) area[f] = 0.5;
    double ax1[3] = {0.2, 1, 0.3}, ax2[3] = {1, 0, 0}, ax3[3] = {0, 0, 1};
    double Rp[9], Rs[9], Rn[9], RpRs[9], I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    rotation_about(ax1, 0.8, Rp);  /* the parent's rotation in the full pose */
    rotation_about(ax2, 1.1, Rs);  /* the part's own */
    rotation_about(ax3, -1.4, Rn); /* a neighbour inside the band turning elsewhere */
    mat_mul(Rp, Rs, RpRs);
    pn_frame_parts p;
    CHECK_OK(t, pn_frame_parts_build(&X, m, NULL, &p));
    /* full pose: the part at Rp Rs, its surroundings at Rp except a neighbour (rows y < 4, 1/3 of
     * every band) at Rn; the field: the part at Rp Rs (its code), the rest at I */
    for (int f = 0; f < nf; f++) {
        double cy = 0;
        for (int k = 0; k < 3; k++) cy += X.V[3 * X.F[3 * f + k] + 1] / 3;
        const int in = m[f] > PN_FRAME_MASK_MIN;
        const double *full = in ? RpRs : cy < 4 ? Rn : Rp;
        memcpy(Jf + 9L * f, full, 9 * sizeof *Jf);
        memcpy(J + 9L * f, in ? RpRs : I, 9 * sizeof *J);
    }
    CHECK_OK(t, pn_frame_apply_parent(&p, m, Jf, area, J));
    double worst_part = 0, worst_rest = 0;
    for (int f = 0; f < nf; f++) {
        if (m[f] > PN_FRAME_MASK_MIN)
            worst_part = fmax(worst_part, max_abs_diff(J + 9L * f, Rs, 9));
        else
            worst_rest = fmax(worst_rest, max_abs_diff(J + 9L * f, I, 9));
    }
    CHECK(t, worst_part < 1e-12, "masked faces get the part's own rotation (%.2e)", worst_part);
    CHECK(t, worst_rest == 0, "unmasked faces are untouched (%.2e)", worst_rest);
    /* a soft value turns by that fraction of the angle: m = 0.5 gives (Rp^T)^0.5 Rp Rs */
    for (int f = 0; f < nf; f++) {
        const int in = m[f] > PN_FRAME_MASK_MIN;
        if (in) m[f] = 0.5;
        memcpy(J + 9L * f, in ? RpRs : I, 9 * sizeof *J);
    }
    double Rpt[9], half[9], want[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) Rpt[3 * i + j] = Rp[3 * j + i];
    pn_rot3_power(Rpt, 0.5, half);
    mat_mul(half, RpRs, want);
    CHECK_OK(t, pn_frame_apply_parent(&p, m, Jf, area, J));
    worst_part = 0;
    for (int f = 0; f < nf; f++)
        if (m[f] > PN_FRAME_MASK_MIN)
            worst_part = fmax(worst_part, max_abs_diff(J + 9L * f, want, 9));
    CHECK(t, worst_part < 1e-12, "half mask: half the parent rotation removed (%.2e)", worst_part);
    /* a mask over the whole grid: one part, no band, J unchanged (no rotation is estimated) */
    {
        double *all = pn_malloc_array((size_t)nf, sizeof *all),
               *J2 = pn_malloc_array((size_t)nf * 9, sizeof *J2);
        for (int f = 0; f < nf; f++) all[f] = 1;
        pn_frame_parts pa;
        CHECK_OK(t, pn_frame_parts_build(&X, all, NULL, &pa));
        CHECK(t, pa.n == 1 && pa.band_at[1] == 0, "whole mask: %d part(s), %d band faces", pa.n,
              pa.n > 0 ? pa.band_at[pa.n] : -1);
        memcpy(J2, J, (size_t)nf * 9 * sizeof *J);
        CHECK_OK(t, pn_frame_apply_parent(&pa, all, Jf, area, J2));
        CHECK(t, memcmp(J2, J, (size_t)nf * 9 * sizeof *J) == 0, "no band: J unchanged");
        pn_frame_parts_free(&pa);
        pn_free(all);
        pn_free(J2);
    }
    /* a non-finite band Jacobian: an error, J unchanged */
    memcpy(half, J, 9 * sizeof *J);
    Jf[9L * p.band[0]] = NAN;
    CHECK_FAILS(t, pn_frame_apply_parent(&p, m, Jf, area, J), PN_ERR_NUMERIC, "non-finite");
    pn_frame_parts_free(&p);
    pn_free(m);
    pn_free(taken);
    pn_free(J);
    pn_free(Jf);
    pn_free(area);
    pn_mesh_free(&X);
}

/* The world frame decodes the paper's field bit for bit; a mask over the whole mesh has no band,
 * so the parent frame gives the same; a real mask leaves the far unmasked region in place. */
PN_TEST(edit, frame_world_is_the_paper_decode) {
    pn_model M;
    pn_model_config c = pn_model_config_default();
    c.width = 8;
    c.n_block = 1;
    c.k_eig = 10;
    c.latent = 8;
    c.dec_width = 16;
    c.dec_layers = 2;
    c.dropout = 0;
    CHECK_OK(t, pn_model_init(&M, &c, 3));
    pn_rng rng;
    pn_rng_init(&rng, 5);
    int last = M.n_lin - 1;
    for (long i = 0; i < 9L * M.dims[last]; i++)
        M.P.data[M.dec_w[last] + i] = (pn_real)(0.05 * pn_rng_normal(&rng));
    pn_mesh X;
    CHECK_OK(t, pn_uv_ellipsoid(&X, 12, 10, 0.6, 1.0, 0.4, 0.3));
    pn_operators op;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = c.k_eig;
    CHECK_OK(t, pn_operators_init(&op, &X, &oo));
    pn_edit e;
    CHECK_OK(t, pn_edit_init(&e, &M, &X, &op));
    CHECK(t, e.frame == PN_EDIT_FRAME_PARENT, "the parent frame is the default");
    pn_real z[8];
    for (int k = 0; k < 8; k++) z[k] = (pn_real)(0.5 * pn_rng_normal(&rng));
    const long n3 = 3L * X.nv;
    double *m = pn_malloc_array((size_t)X.nf, sizeof *m),
           *ones = pn_malloc_array((size_t)X.nf, sizeof *ones);
    double *A = pn_malloc_array((size_t)n3, sizeof *A), *B = pn_malloc_array((size_t)n3, sizeof *B);
    double *w = pn_malloc_array((size_t)X.nv, sizeof *w);
    pn_real *Z = pn_malloc_array((size_t)X.nf * 8, sizeof *Z);
    for (int f = 0; f < X.nf; f++) {
        double cy = 0;
        for (int k = 0; k < 3; k++) cy += X.V[3 * X.F[3 * f + k] + 1] / 3;
        m[f] = cy > 0.55 ? 1.0 : 0.0; /* the cap above y = 0.55 */
        ones[f] = 1;
    }
    for (int mode = 0; mode < 2; mode++) {
        e.frame = PN_EDIT_FRAME_WORLD;
        CHECK_OK(t, pn_edit_partial(&e, NULL, z, 0.7, m, (pn_edit_mode)mode, A));
        pn_edit_field_lerp(Z, X.nf, 8, NULL, z, 0.7, m);
        int any = pn_edit_anchor_weights(&X, (const double *const *)&m, 1, w);
        CHECK_OK(t, pn_edit_decode(&e, Z, any ? w : NULL, (pn_edit_mode)mode, B));
        CHECK(t, memcmp(A, B, (size_t)n3 * sizeof *A) == 0, "mode %d: world = the paper's decode",
              mode);
        CHECK_OK(t, pn_edit_partial(&e, NULL, z, 1.0, ones, (pn_edit_mode)mode, A));
        e.frame = PN_EDIT_FRAME_PARENT;
        CHECK_OK(t, pn_edit_partial(&e, NULL, z, 1.0, ones, (pn_edit_mode)mode, B));
        CHECK(t, max_abs_diff(A, B, (int)n3) == 0, "mode %d: a whole-mesh mask has no band (%.2e)",
              mode, max_abs_diff(A, B, (int)n3));
    }
    e.frame = PN_EDIT_FRAME_WORLD;
    CHECK_OK(t, pn_edit_partial(&e, NULL, z, 1.0, m, PN_EDIT_RESIDUAL, A));
    e.frame = PN_EDIT_FRAME_PARENT;
    CHECK_OK(t, pn_edit_partial(&e, NULL, z, 1.0, m, PN_EDIT_RESIDUAL, B));
    double diff = max_abs_diff(A, B, (int)n3), far[2] = {0, 0};
    for (int v = 0; v < X.nv; v++)
        if (X.V[3 * v + 1] < -0.2)
            for (int k = 0; k < 3; k++) {
                far[0] = fmax(far[0], fabs(A[3 * v + k] - X.V[3 * v + k]));
                far[1] = fmax(far[1], fabs(B[3 * v + k] - X.V[3 * v + k]));
            }
    pn_test_note_error(t, "far region moved, parent / world", far[1] / far[0]);
    CHECK(t, diff > 1e-6, "the parent frame changes a real partial edit (%.2e)", diff);
    CHECK(t, far[1] < 1.5 * far[0] + 1e-9,
          "the far unmasked region moves no more than in the "
          "world frame (parent %.2e, world %.2e)",
          far[1], far[0]);
    pn_free(m);
    pn_free(ones);
    pn_free(A);
    pn_free(B);
    pn_free(w);
    pn_free(Z);
    pn_edit_free(&e);
    pn_operators_free(&op);
    pn_mesh_free(&X);
    pn_model_free(&M);
}

/* The shipped body model, held-out b15: raising the left arm to fly01 with the larm mask.  The
 * paper's world frame folds the arm (it keeps the torso's rotation of the full pose, error ~0.30 m
 * inside the mask); the parent frame must be at least twice as close to the part-only truth. */
PN_TEST(models, body_arm_edit_parent_frame_beats_world) {
    const char *names[3] = {"mh_body_xl/templates/b15_rest.ply", "mh_body_xl/poses/b15_fly01.ply",
                            "mh_body_xl/poses/b15_fly01-larmonly.ply"};
    char path[3][4096], maskp[4096];
    for (int i = 0; i < 3; i++) {
        const char *p = pn_test_shared_data(t, names[i]);
        if (!p) return;
        snprintf(path[i], sizeof path[i], "%s", p);
    }
    const char *mp = pn_test_shared_data(t, "mh_body_xl/masks/larm.npy");
    if (!mp) return;
    snprintf(maskp, sizeof maskp, "%s", mp);
    if (access("models/body.safetensors", F_OK) != 0) {
        pn_test_skip(t, "models/body.safetensors absent");
        return;
    }
    pn_edit_session S;
    CHECK_OK(t, pn_edit_session_open(&S, "models/body.safetensors", path[0], ""));
    if (t->failures) return;
    pn_mesh G;
    CHECK_OK(t, pn_mesh_read(&G, path[2]));
    const int nv = S.X.nv, nf = S.X.nf;
    double *m = pn_malloc_array((size_t)nf, sizeof *m),
           *V = pn_malloc_array(3 * (size_t)nv, sizeof *V);
    uint8_t *sel = pn_calloc((size_t)nv, 1);
    pn_real *z = pn_malloc_array((size_t)S.e.r, sizeof *z);
    CHECK_OK(t, pn_edit_session_mask(&S, maskp, 0, PN_MASK_MAJORITY, 0, m));
    CHECK_OK(t, pn_edit_session_code(&S, path[1], z));
    for (int f = 0; f < nf; f++)
        if (m[f] > 0)
            for (int k = 0; k < 3; k++) sel[S.X.F[3 * f + k]] = 1;
    double err[2];
    for (int fr = 0; fr < 2; fr++) {
        S.e.frame = fr ? PN_EDIT_FRAME_WORLD : PN_EDIT_FRAME_PARENT;
        CHECK_OK(t, pn_edit_partial(&S.e, NULL, z, 1.0, m, PN_EDIT_RESIDUAL, V));
        double in = 0, n = 0;
        for (int v = 0; v < nv; v++)
            if (sel[v]) {
                double d = 0;
                for (int k = 0; k < 3; k++)
                    d += (V[3 * v + k] - G.V[3 * v + k]) * (V[3 * v + k] - G.V[3 * v + k]);
                in += sqrt(d);
                n++;
            }
        err[fr] = in / n;
    }
    pn_test_note_error(t, "mean error inside the arm, parent frame (m)", err[0]);
    CHECK(t, err[0] < 0.5 * err[1], "parent %.4f m vs world %.4f m inside the mask", err[0],
          err[1]);
    CHECK(t, err[0] < 0.15, "parent frame within 0.15 m of the truth inside the arm: %.4f", err[0]);
    pn_free(m);
    pn_free(V);
    pn_free(sel);
    pn_free(z);
    pn_mesh_free(&G);
    pn_edit_session_free(&S);
}
