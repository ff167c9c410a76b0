/* tests/test_render_raster.c — the rasteriser against analytic facts: background where nothing
 * projects, exact coverage of a known square, flat-shading intensities, two-sided lighting, mask
 * colours exactly on the masked faces' pixels, coverage matching the projected triangles, camera
 * fitting, and a reference image (tests/data/render_icosphere.png) within a stated tolerance.
 * Shape legend: nv, nf of the test meshes; w x h pixels.
 */
#include "test_util.h"
#include "render/render.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

/* The square [-1, 1]^2 in the plane z = 0, counter-clockwise seen from +z: face 0 is the lower
 * right triangle (x > y), face 1 the upper left. */
static pn_status make_square(pn_mesh *m) {
    pn_status s = pn_mesh_alloc(m, 4, 2, 0);
    if (s != PN_OK) return s;
    const double V[12] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
    const int32_t F[6] = {0, 1, 2, 0, 2, 3};
    memcpy(m->V, V, sizeof V);
    memcpy(m->F, F, sizeof F);
    return PN_OK;
}

/* Unit icosphere: the icosahedron subdivided `levels` times (42 v / 80 f for one level), outward
 * counter-clockwise faces. */
static pn_status make_icosphere(pn_mesh *m, int levels) {
    const double p = (1 + sqrt(5.0)) / 2;
    const double V0[12][3] = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                              {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
    const int F0[20][3] = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11},
                           {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                           {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8}, {3, 8, 9},
                           {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    int nv = 12, nf = 20, cap_f = 20 << (2 * levels), cap_v = cap_f / 2 + 2;   /* Euler: v = f/2 + 2 */
    double *V = malloc(sizeof(double) * 3 * cap_v);
    int *F = malloc(sizeof(int) * 3 * cap_f), *E = malloc(sizeof(int) * 3 * 3 * cap_f);
    for (int i = 0; i < 12; i++) {
        double n = sqrt(V0[i][0] * V0[i][0] + V0[i][1] * V0[i][1] + V0[i][2] * V0[i][2]);
        for (int k = 0; k < 3; k++) V[3 * i + k] = V0[i][k] / n;
    }
    memcpy(F, F0, sizeof F0);
    for (int l = 0; l < levels; l++) {
        int ne = 0, *G = malloc(sizeof(int) * 12 * nf);
        for (int f = 0; f < nf; f++) {
            int mid[3];
            for (int k = 0; k < 3; k++) {
                int a = F[3 * f + k], b = F[3 * f + (k + 1) % 3], lo = a < b ? a : b, hi = a ^ b ^ lo;
                int found = -1;
                for (int e = 0; e < ne; e++) if (E[3 * e] == lo && E[3 * e + 1] == hi) found = E[3 * e + 2];
                if (found < 0) {
                    double q[3], n = 0;
                    for (int j = 0; j < 3; j++) { q[j] = V[3 * a + j] + V[3 * b + j]; n += q[j] * q[j]; }
                    for (int j = 0; j < 3; j++) V[3 * nv + j] = q[j] / sqrt(n);
                    E[3 * ne] = lo; E[3 * ne + 1] = hi; E[3 * ne + 2] = found = nv++;
                    ne++;
                }
                mid[k] = found;   /* mid[k] is the midpoint of edge (k, k+1) */
            }
            int a = F[3 * f], b = F[3 * f + 1], c = F[3 * f + 2];
            int T[4][3] = {{a, mid[0], mid[2]}, {b, mid[1], mid[0]}, {c, mid[2], mid[1]},
                           {mid[0], mid[1], mid[2]}};
            memcpy(G + 12 * f, T, sizeof T);
        }
        nf *= 4;
        memcpy(F, G, sizeof(int) * 3 * nf);
        free(G);
    }
    pn_status s = pn_mesh_alloc(m, nv, nf, 0);
    if (s == PN_OK) {
        memcpy(m->V, V, sizeof(double) * 3 * nv);
        for (int i = 0; i < 3 * nf; i++) m->F[i] = F[i];
    }
    free(V); free(F); free(E);
    return s;
}

static void opts_test(pn_render_opts *o, int w, int h) {
    pn_render_opts_default(o);
    o->width = w;
    o->height = h;
    o->supersample = 1;
    o->shading = PN_RENDER_UNLIT;
    memcpy(o->background, (uint8_t[4]){10, 20, 30, 255}, 4);
    memcpy(o->base_rgb, (uint8_t[3]){200, 100, 50}, 3);
}

static const uint8_t *px(const pn_image *im, int i, int j) { return im->rgba + 4 * ((size_t)j * im->w + i); }
static int same(const uint8_t *a, const uint8_t *b, int n) { return !memcmp(a, b, (size_t)n); }

PN_TEST(render, icosphere_outward) {
    pn_mesh m;
    CHECK_OK(t, make_icosphere(&m, 1));
    CHECK(t, m.nv == 42 && m.nf == 80, "icosphere has %d v, %d f (want 42, 80)", m.nv, m.nf);
    int bad = 0;
    for (int f = 0; f < m.nf; f++) {   /* outward: (b - a) x (c - a) . centroid > 0 */
        const double *a = m.V + 3 * m.F[3 * f], *b = m.V + 3 * m.F[3 * f + 1], *c = m.V + 3 * m.F[3 * f + 2];
        double u[3], v[3], n[3];
        for (int k = 0; k < 3; k++) { u[k] = b[k] - a[k]; v[k] = c[k] - a[k]; }
        n[0] = u[1] * v[2] - u[2] * v[1]; n[1] = u[2] * v[0] - u[0] * v[2]; n[2] = u[0] * v[1] - u[1] * v[0];
        bad += n[0] * (a[0] + b[0] + c[0]) + n[1] * (a[1] + b[1] + c[1]) + n[2] * (a[2] + b[2] + c[2]) <= 0;
    }
    CHECK(t, bad == 0, "%d faces point inward", bad);
    pn_mesh_free(&m);
}

/* Orthographic view of the square, 64 x 64 showing [-2, 2]^2: the square covers pixel columns and
 * rows 16..47 exactly (centres (i + 0.5) / 16 - 2 in [-1, 1]); everything else is background. */
PN_TEST(render, square_coverage_exact) {
    pn_mesh m;
    CHECK_OK(t, make_square(&m));
    pn_render_opts o;
    opts_test(&o, 64, 64);
    pn_render_camera cam;
    pn_render_camera_ortho(&cam, (double[3]){0, 0, 0}, (double[3]){0, 0, 1}, (double[3]){0, 1, 0},
                           2.0, 64, 64);
    pn_render_item it = {.mesh = &m};
    pn_image im;
    int32_t *fid = pn_malloc(64 * 64 * sizeof *fid), *iid = pn_malloc(64 * 64 * sizeof *iid);
    CHECK_OK(t, pn_render_scene(&im, &it, 1, &cam, &o, 0, 1, fid, iid));
    int wrong = 0, wrong_face = 0;
    for (int j = 0; j < 64; j++)
        for (int i = 0; i < 64; i++) {
            int inside = i >= 16 && i <= 47 && j >= 16 && j <= 47;
            const uint8_t want[4] = {inside ? 200 : 10, inside ? 100 : 20, inside ? 50 : 30, 255};
            wrong += !same(px(&im, i, j), want, 4);
            double x = (i + 0.5) / 16 - 2, y = 2 - (j + 0.5) / 16;
            int want_face = !inside ? -1 : x >= y ? 0 : 1;   /* the diagonal goes to face 0 (first) */
            wrong_face += fid[j * 64 + i] != want_face || iid[j * 64 + i] != (inside ? 0 : -1);
        }
    CHECK(t, wrong == 0, "%d of 4096 pixels differ from the analytic coverage", wrong);
    CHECK(t, wrong_face == 0, "%d pixels have the wrong face id", wrong_face);
    pn_image_free(&im);
    pn_free(fid);
    pn_free(iid);
    pn_mesh_free(&m);
}

/* Lit square facing the camera with a headlight: n.l = n.h = 1, so every covered pixel is
 * c (ambient + diffuse) + 255 specular; with the light 60 degrees off the normal (n.l = 1/2) and no
 * specular it is c (ambient + diffuse / 2); seen from behind (two-sided) the same. */
PN_TEST(render, flat_shading_intensity) {
    pn_mesh m;
    CHECK_OK(t, make_square(&m));
    pn_render_opts o;
    opts_test(&o, 32, 32);
    o.shading = PN_RENDER_FLAT;
    memcpy(o.base_rgb, (uint8_t[3]){100, 150, 200}, 3);
    o.ambient = 0.2; o.diffuse = 0.5; o.specular = 0.2; o.shininess = 10;
    o.light_dir[0] = 0; o.light_dir[1] = 0; o.light_dir[2] = 1;
    pn_render_item it = {.mesh = &m};
    struct { double back_z, lx, ly, lz, spec; int shading; uint8_t want[3]; } cases[] = {
        {1, 0, 0, 1, 0.2, PN_RENDER_FLAT, {121, 156, 191}},      /* 100*.7+51, 150*.7+51, 200*.7+51 */
        {1, 0, 0, 1, 0.2, PN_RENDER_SMOOTH, {121, 156, 191}},    /* flat mesh: same normals */
        {1, sqrt(3.0) / 2, 0, 0.5, 0, PN_RENDER_FLAT, {45, 68, 90}},  /* c*(0.2+0.25) rounded */
        {-1, 0, 0, 1, 0.2, PN_RENDER_FLAT, {121, 156, 191}},     /* back face, flipped normal */
    };
    for (int c = 0; c < 4; c++) {
        o.light_dir[0] = cases[c].lx; o.light_dir[1] = cases[c].ly; o.light_dir[2] = cases[c].lz;
        o.specular = cases[c].spec;
        o.shading = cases[c].shading;
        pn_render_camera cam;
        pn_render_camera_ortho(&cam, (double[3]){0, 0, 0}, (double[3]){0, 0, cases[c].back_z},
                               (double[3]){0, 1, 0}, 2.0, 32, 32);
        pn_image im;
        CHECK_OK(t, pn_render_scene(&im, &it, 1, &cam, &o, 0, 1, NULL, NULL));
        int wrong = 0, covered = 0;
        for (int j = 8; j < 24; j++)
            for (int i = 8; i < 24; i++) { covered++; wrong += !same(px(&im, i, j), cases[c].want, 3); }
        const uint8_t *q = px(&im, 16, 16);
        CHECK(t, wrong == 0, "case %d: %d of %d pixels differ; centre is (%d %d %d), want (%d %d %d)",
              c, wrong, covered, q[0], q[1], q[2], cases[c].want[0], cases[c].want[1], cases[c].want[2]);
        pn_image_free(&im);
    }
    pn_mesh_free(&m);
}

/* The mask colour appears exactly on the pixels of masked faces (unlit), and lit pixels of masked
 * faces keep the mask's hue (pure red stays (r, 0, 0)) while the others stay grey. */
PN_TEST(render, mask_colour_exact) {
    pn_mesh m;
    CHECK_OK(t, make_icosphere(&m, 2));
    uint8_t *mask = pn_malloc((size_t)m.nf), *fcol = pn_malloc((size_t)m.nf * 3);
    for (int f = 0; f < m.nf; f++) {
        double cx = 0;
        for (int k = 0; k < 3; k++) cx += m.V[3 * m.F[3 * f + k]] / 3;
        mask[f] = cx > 0.2;
    }
    const uint8_t on[3] = {255, 0, 0}, off[3] = {128, 128, 128};
    pn_render_mask_colors(fcol, mask, m.nf, on, off);
    pn_render_opts o;
    opts_test(&o, 96, 80);
    o.azimuth_deg = 35;
    o.elevation_deg = 20;
    o.specular = 0;
    pn_render_item it = {.mesh = &m, .fcolor = fcol};
    pn_render_camera cam;
    pn_render_camera_fit(&cam, &it, 1, &o, o.width, o.height);
    int32_t *fid = pn_malloc(96 * 80 * sizeof *fid);
    for (int pass = 0; pass < 2; pass++) {
        o.shading = pass == 0 ? PN_RENDER_UNLIT : PN_RENDER_FLAT;
        pn_image im;
        CHECK_OK(t, pn_render_scene(&im, &it, 1, &cam, &o, 0, 1, fid, NULL));
        int wrong = 0, n_on = 0, n_off = 0, n_bg = 0;
        for (int p = 0; p < 96 * 80; p++) {
            const uint8_t *c = im.rgba + 4 * p;
            int f = fid[p];
            if (f < 0) { n_bg++; wrong += !same(c, o.background, 4); continue; }
            if (mask[f]) n_on++; else n_off++;
            if (pass == 0) wrong += !same(c, mask[f] ? on : off, 3);
            else if (mask[f]) wrong += !(c[0] > 0 && c[1] == 0 && c[2] == 0);
            else wrong += !(c[0] == c[1] && c[1] == c[2] && c[0] > 0);
        }
        CHECK(t, wrong == 0, "pass %d: %d pixels disagree with the mask", pass, wrong);
        CHECK(t, n_on > 200 && n_off > 200 && n_bg > 500, "pass %d: %d on, %d off, %d background",
              pass, n_on, n_off, n_bg);
        pn_image_free(&im);
    }
    /* Coverage matches geometry: a covered pixel centre lies in its face's projected triangle,
     * a background centre lies in no projected triangle. */
    int bad = 0;
    double (*P)[2] = pn_malloc((size_t)m.nv * sizeof *P);
    for (int i = 0; i < m.nv; i++) {
        double d;
        pn_render_camera_project(&cam, m.V + 3 * i, &P[i][0], &P[i][1], &d);
    }
    for (int p = 0; p < 96 * 80; p++) {
        double qx = p % 96 + 0.5, qy = p / 96 + 0.5;
        int inside_any = 0, inside_own = 0;
        for (int f = 0; f < m.nf; f++) {
            const double *a = P[m.F[3 * f]], *b = P[m.F[3 * f + 1]], *c = P[m.F[3 * f + 2]];
            double e0 = (c[0] - b[0]) * (qy - b[1]) - (c[1] - b[1]) * (qx - b[0]);
            double e1 = (a[0] - c[0]) * (qy - c[1]) - (a[1] - c[1]) * (qx - c[0]);
            double e2 = (b[0] - a[0]) * (qy - a[1]) - (b[1] - a[1]) * (qx - a[0]);
            int in = (e0 >= -1e-9 && e1 >= -1e-9 && e2 >= -1e-9) || (e0 <= 1e-9 && e1 <= 1e-9 && e2 <= 1e-9);
            inside_any |= in;
            if (f == fid[p]) inside_own = in;
        }
        bad += fid[p] < 0 ? inside_any : !inside_own;
    }
    CHECK(t, bad == 0, "%d pixels where the face id disagrees with the projected triangles", bad);
    pn_free(P);
    pn_free(fid);
    pn_free(mask);
    pn_free(fcol);
    pn_mesh_free(&m);
}

/* Fitting keeps every vertex inside the image less the margin, and is tight (some vertex within
 * 1.5 px of the margin), for perspective and orthographic cameras and several directions. */
PN_TEST(render, camera_fit_tight) {
    pn_mesh m;
    CHECK_OK(t, make_icosphere(&m, 1));
    for (int i = 0; i < m.nv; i++) { m.V[3 * i] *= 2.5; m.V[3 * i + 1] += 4; }   /* ellipsoid, off centre */
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.margin = 0.1;
    double dirs[][2] = {{0, 0}, {30, 20}, {-70, 45}, {180, -30}, {10, 90}};
    for (int fov = 0; fov < 2; fov++)
        for (int up = 0; up < 3; up++)
            for (int d = 0; d < 5; d++) {
                o.fov_deg = fov ? 25 : 0;
                o.up_axis = up;
                o.azimuth_deg = dirs[d][0];
                o.elevation_deg = dirs[d][1];
                pn_render_item it = {.mesh = &m};
                pn_render_camera cam;
                pn_render_camera_fit(&cam, &it, 1, &o, 200, 120);
                double slack = 1e9;
                int outside = 0;
                for (int i = 0; i < m.nv; i++) {
                    double x, y, dep;
                    outside += !pn_render_camera_project(&cam, m.V + 3 * i, &x, &y, &dep);
                    double sx = fmin(x - 20, 180 - x), sy = fmin(y - 12, 108 - y);
                    outside += sx < -1e-6 || sy < -1e-6;
                    slack = fmin(slack, fmin(sx, sy));
                }
                CHECK(t, outside == 0 && slack < 1.5, "fov %d up %d dir %d: %d outside, slack %.3f px",
                      fov, up, d, outside, slack);
            }
    /* Direction conventions: y up, az = el = 0 looks from +z with x to the right. */
    o.up_axis = 1; o.azimuth_deg = 0; o.elevation_deg = 0;
    pn_render_item it = {.mesh = &m};
    pn_render_camera cam;
    pn_render_camera_fit(&cam, &it, 1, &o, 100, 100);
    CHECK(t, fabs(cam.back[2] - 1) < 1e-12 && fabs(cam.right[0] - 1) < 1e-12 && fabs(cam.up[1] - 1) < 1e-12,
          "y-up front camera basis: back (%g %g %g)", cam.back[0], cam.back[1], cam.back[2]);
    o.up_axis = 2; o.azimuth_deg = 90;
    pn_render_camera_fit(&cam, &it, 1, &o, 100, 100);
    CHECK(t, fabs(cam.back[0] - 1) < 1e-12 && fabs(cam.up[2] - 1) < 1e-12,
          "z-up, azimuth 90: back (%g %g %g), want +x", cam.back[0], cam.back[1], cam.back[2]);
    o.elevation_deg = 90;
    pn_render_camera_fit(&cam, &it, 1, &o, 100, 100);
    CHECK(t, fabs(cam.back[2] - 1) < 1e-12, "elevation 90 looks down the up axis");
    pn_mesh_free(&m);
}

/* Reference image: a smooth, wireframed icosphere coloured by height (viridis) from a known
 * perspective camera, 64 x 64, 3 x 3 supersampling.  Tolerance: a pixel "differs" when a channel
 * is off by more than 8; at most 1 % of the pixels (40) may differ (rounding, libm, compiler
 * contraction).  PN_RENDER_UPDATE_REFERENCE=1 rewrites the file. */
PN_TEST(render, reference_icosphere) {
    pn_mesh m;
    CHECK_OK(t, make_icosphere(&m, 2));
    double *z = pn_malloc((size_t)m.nv * sizeof *z);
    for (int i = 0; i < m.nv; i++) z[i] = m.V[3 * i + 1];
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = o.height = 64;
    o.azimuth_deg = 30;
    o.elevation_deg = 20;
    o.wireframe = 1;
    o.wire_width = 0.6;
    pn_render_item it = {.mesh = &m, .vscalar = z};
    pn_image im;
    CHECK_OK(t, pn_render_grid_image(&im, &it, 1, 1, (o.colorbar = 0, &o)));
    const char *ref = "tests/data/render_icosphere.png";
    if (getenv("PN_RENDER_UPDATE_REFERENCE")) CHECK_OK(t, pn_image_write_png(&im, ref));
    pn_image want;
    CHECK_OK(t, pn_image_read_png(&want, ref));
    if (want.rgba && want.w == im.w && want.h == im.h) {
        int differ = 0, maxd = 0;
        for (int p = 0; p < im.w * im.h; p++) {
            int d = 0;
            for (int k = 0; k < 4; k++) d = abs(im.rgba[4 * p + k] - want.rgba[4 * p + k]) > d ? abs(im.rgba[4 * p + k] - want.rgba[4 * p + k]) : d;
            differ += d > 8;
            if (d > maxd) maxd = d;
        }
        pn_test_note_error(t, "max channel difference", maxd);
        CHECK(t, differ <= 40, "%d pixels differ by more than 8 from %s (max %d); wrote %s", differ,
              ref, maxd, (pn_image_write_png(&im, pn_test_tmp_path(t, "got.png")), pn_test_tmp_path(t, "got.png")));
    } else {
        CHECK(t, 0, "reference %s missing or of another size", ref);
    }
    /* Analytic facts of the same image: the corners are background, the centre is covered. */
    CHECK(t, same(px(&im, 0, 0), o.background, 4) && same(px(&im, 63, 63), o.background, 4),
          "corners are background");
    CHECK(t, !same(px(&im, 32, 32), o.background, 3), "centre is covered");
    pn_image_free(&want);
    pn_image_free(&im);
    pn_free(z);
    pn_mesh_free(&m);
}

/* The same scene gives the same bytes: PNG files from 1 and 2 threads, and a second run. */
PN_TEST(render, deterministic_bytes) {
    pn_mesh m;
    CHECK_OK(t, make_icosphere(&m, 2));
    double *d = pn_malloc((size_t)m.nv * sizeof *d);
    for (int i = 0; i < m.nv; i++) d[i] = m.V[3 * i] * m.V[3 * i + 2];
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = 120; o.height = 100;
    o.wireframe = 1;
    pn_render_item it[2] = {{.mesh = &m, .caption = "plain"}, {.mesh = &m, .vscalar = d, .caption = "xz"}};
    char path[3][512];
    int saved = omp_get_max_threads();
    for (int r = 0; r < 3; r++) {
        omp_set_num_threads(r == 1 ? 1 : 2);
        snprintf(path[r], sizeof path[r], "%s", pn_test_tmp_path(t, r == 0 ? "a.png" : r == 1 ? "b.png" : "c.png"));
        CHECK_OK(t, pn_render_grid(path[r], it, 2, 2, &o));
    }
    omp_set_num_threads(saved);
    unsigned char *buf[3] = {0};
    size_t len[3] = {0};
    for (int r = 0; r < 3; r++) {
        FILE *f = fopen(path[r], "rb");
        CHECK(t, f != NULL, "open %s", path[r]);
        if (!f) continue;
        buf[r] = malloc(1 << 20);
        len[r] = fread(buf[r], 1, 1 << 20, f);
        fclose(f);
    }
    CHECK(t, len[0] > 100 && len[0] == len[1] && len[0] == len[2] && buf[1] && buf[2] &&
             !memcmp(buf[0], buf[1], len[0]) && !memcmp(buf[0], buf[2], len[0]),
          "PNG bytes differ between runs (%zu, %zu, %zu bytes)", len[0], len[1], len[2]);
    for (int r = 0; r < 3; r++) free(buf[r]);
    pn_free(d);
    pn_mesh_free(&m);
}

/* Second reference: a flat-shaded tetrahedron with per-face part colours (the qualitative
 * palette) on a transparent background, orthographic, 48 x 48 (an RGBA PNG).  Same tolerance as
 * above; plus: fully transparent corners, three faces in view, and every pixel whose 3 x 3
 * neighbourhood sees one face is a shade of that face's part colour (channels proportional to the
 * palette colour within rounding). */
PN_TEST(render, reference_tetra_parts) {
    pn_mesh m;
    CHECK_OK(t, pn_mesh_alloc(&m, 4, 4, 0));
    const double V[12] = {1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1};
    const int32_t F[12] = {0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2};
    memcpy(m.V, V, sizeof V);
    memcpy(m.F, F, sizeof F);
    int32_t labels[4] = {0, 1, 2, 4};
    uint8_t fcol[12], off[3] = {0, 0, 0};
    pn_render_label_colors(fcol, labels, 4, off);
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = o.height = 48;
    o.fov_deg = 0;
    o.azimuth_deg = 50;   /* near the direction of vertex 0: three faces in view */
    o.elevation_deg = 30;
    o.shading = PN_RENDER_FLAT;
    o.specular = 0;
    o.background[3] = 0;
    pn_render_item it = {.mesh = &m, .fcolor = fcol};
    pn_image im, want;
    CHECK_OK(t, pn_render_grid_image(&im, &it, 1, 1, &o));
    const char *ref = "tests/data/render_tetra_parts.png";
    if (getenv("PN_RENDER_UPDATE_REFERENCE")) CHECK_OK(t, pn_image_write_png(&im, ref));
    CHECK_OK(t, pn_image_read_png(&want, ref));
    if (want.rgba && want.w == im.w && want.h == im.h) {
        int differ = 0, maxd = 0;
        for (int p = 0; p < im.w * im.h; p++) {
            int d = 0;
            for (int k = 0; k < 4; k++) {
                int e = abs(im.rgba[4 * p + k] - want.rgba[4 * p + k]);
                if (e > d) d = e;
            }
            differ += d > 8;
            if (d > maxd) maxd = d;
        }
        pn_test_note_error(t, "max channel difference", maxd);
        CHECK(t, differ <= 23, "%d pixels differ by more than 8 from %s (max %d)", differ, ref, maxd);
    } else {
        CHECK(t, 0, "reference %s missing or of another size", ref);
    }
    /* pixels whose 3 x 3 neighbourhood sees one face are a pure shade of that face's colour */
    pn_render_camera cam;
    pn_render_camera_fit(&cam, &it, 1, &o, 48, 48);
    int32_t fid[48 * 48];
    pn_image sc;
    CHECK_OK(t, pn_render_scene(&sc, &it, 1, &cam, &o, 0, 1, fid, NULL));
    CHECK(t, sc.rgba && !memcmp(sc.rgba, im.rgba, 48 * 48 * 4), "the 1-panel layout is the scene");
    int bad = 0, interior = 0, faces_seen[4] = {0, 0, 0, 0};
    for (int j = 1; j < 47; j++)
        for (int i = 1; i < 47; i++) {
            int f = fid[j * 48 + i], uniform = f >= 0;
            for (int dj = -1; dj <= 1; dj++)
                for (int di = -1; di <= 1; di++) uniform &= fid[(j + dj) * 48 + i + di] == f;
            if (!uniform) continue;
            interior++;
            faces_seen[f] = 1;
            const uint8_t *c = im.rgba + 4 * (j * 48 + i), *q = fcol + 3 * f;
            int qm = q[0] > q[1] ? (q[0] > q[2] ? 0 : 2) : (q[1] > q[2] ? 1 : 2);
            double sh = (double)c[qm] / q[qm];
            int ok = c[3] == 255 && sh > 0 && sh <= 1.0001;
            for (int k = 0; k < 3; k++) ok &= fabs(c[k] - sh * q[k]) <= 1.5;
            bad += !ok;
        }
    CHECK(t, interior > 300 && bad == 0 && faces_seen[0] + faces_seen[1] + faces_seen[2] + faces_seen[3] == 3,
          "%d of %d interior pixels are not a shade of their part colour; %d faces seen", bad, interior,
          faces_seen[0] + faces_seen[1] + faces_seen[2] + faces_seen[3]);
    pn_image_free(&sc);
    CHECK(t, im.rgba[3] == 0 && im.rgba[4 * (48 * 48 - 1) + 3] == 0, "corners are transparent");
    pn_image_free(&want);
    pn_image_free(&im);
    pn_mesh_free(&m);
}
