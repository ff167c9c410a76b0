/* src/train/experiment_figures.c — the experiment's figures: the interpolation error per frame
 * (a line plot) and the per-vertex error heat maps of a middle frame and of a partial pose
 * (render/) (experiment_impl.h).
 */
#include "train/experiment_impl.h"
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ---- figures -------------------------------------------------------------------------------- */

static void plot_line(pn_image *im, double x0, double y0, double x1, double y1, const uint8_t c[4]) {
    double L = fmax(fabs(x1 - x0), fabs(y1 - y0));
    int n = (int)(2 * L) + 1;
    for (int i = 0; i <= n; i++) {
        double u = (double)i / n;
        pn_image_fill_rect(im, (int)(x0 + u * (x1 - x0)) - 1, (int)(y0 + u * (y1 - y0)) - 1, 3, 3, c);
    }
}

/* MSE per frame of the first sequence's frame count, averaged over the sequences with that
 * count and over the runs, one line per method (log scale when the range spans > 10x). */
pn_status pn_exp_figure_interp(const items *it, const method *ms, int nm, const char *path) {
    if (it->n_seq == 0) return PN_OK;
    const int nfr = it->seq[0].n, W = 900, H = 520, L = 110, R = 230, T = 40, B = 60;
    double *y = pn_calloc((size_t)nm * nfr, sizeof *y);
    if (!y) return PN_ERR_NOMEM;
    double lo = INFINITY, hi = 0;
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_ARAP) continue;
        for (int k = 0; k < nfr; k++) {
            double s = 0;
            int c = 0, f0 = 0;
            for (int q = 0; q < it->n_seq; q++) {
                if (it->seq[q].n == nfr)
                    for (int r = 0; r < ms[i].n_runs; r++)
                        if (isfinite(ms[i].runs[r].frame_mse[f0 + k])) { s += ms[i].runs[r].frame_mse[f0 + k]; c++; }
                f0 += it->seq[q].n;
            }
            y[(long)i * nfr + k] = c ? s / c : NAN;
            if (c && s / c > 0) { lo = fmin(lo, s / c); hi = fmax(hi, s / c); }
        }
    }
    if (!(hi > 0)) { pn_free(y); return PN_OK; }
    int logy = hi / lo > 10;
    if (logy) { lo = log10(lo); hi = log10(hi); } else lo = 0;
    if (hi <= lo) hi = lo + 1;
    const uint8_t white[4] = {255, 255, 255, 255}, black[4] = {40, 40, 40, 255};
    const uint8_t grey[4] = {220, 220, 220, 255};
    pn_image im;
    pn_status s = pn_image_init(&im, W, H, white);
    if (s != PN_OK) { pn_free(y); return s; }
    char buf[64];
    for (int g = 0; g <= 4; g++) {
        double v = lo + (hi - lo) * g / 4;
        int py = T + (int)((H - T - B) * (1 - (double)g / 4));
        pn_image_fill_rect(&im, L, py, W - L - R, 1, grey);
        snprintf(buf, sizeof buf, "%.2e", logy ? pow(10, v) : v);
        pn_image_draw_text(&im, 8, py - 8, buf, 2, black);
    }
    for (int k = 0; k < nfr; k++) {
        int px = L + (int)((W - L - R) * (nfr > 1 ? (double)k / (nfr - 1) : 0));
        snprintf(buf, sizeof buf, "%.2f", it->seq[0].t[k]);
        pn_image_draw_text(&im, px - 20, H - B + 10, buf, 2, black);
    }
    pn_image_fill_rect(&im, L, T, 2, H - T - B, black);
    pn_image_fill_rect(&im, L, H - B, W - L - R, 2, black);
    pn_image_draw_text(&im, L, 8, "interpolation MSE per frame (t)", 2, black);
    int leg = 0;
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_ARAP) continue;
        uint8_t rgb[3], c[4];
        pn_palette_rgb(leg, rgb);
        c[0] = rgb[0]; c[1] = rgb[1]; c[2] = rgb[2]; c[3] = 255;
        double px0 = 0, py0 = 0;
        int have = 0;
        for (int k = 0; k < nfr; k++) {
            double v = y[(long)i * nfr + k];
            if (!isfinite(v) || v <= 0) { have = 0; continue; }
            double vv = logy ? log10(v) : v;
            double px = L + (W - L - R) * (nfr > 1 ? (double)k / (nfr - 1) : 0);
            double py = T + (H - T - B) * (1 - (vv - lo) / (hi - lo));
            if (have) plot_line(&im, px0, py0, px, py, c);
            pn_image_fill_rect(&im, (int)px - 3, (int)py - 3, 7, 7, c);
            px0 = px; py0 = py; have = 1;
        }
        pn_image_fill_rect(&im, W - R + 15, T + 24 * leg + 6, 20, 6, c);
        pn_image_draw_text(&im, W - R + 42, T + 24 * leg, ms[i].name, 2, black);
        leg++;
    }
    s = pn_image_write_png(&im, path);
    pn_image_free(&im);
    pn_free(y);
    return s;
}

/* Panels: the true shape, then every method's result (fig_part or fig_interp of its first run)
 * coloured by the per-vertex distance to the true shape (centred first when `centre`). */
pn_status pn_exp_figure_heatmap(const char *tmpl, const char *truth, const method *ms, int nm,
                                int which, int centre, const char *path) {
    pn_mesh X = {0}, G = {0};
    pn_status s;
    if ((s = pn_mesh_read(&X, tmpl)) != PN_OK) return s;
    if ((s = pn_mesh_read(&G, truth)) != PN_OK) { pn_mesh_free(&X); return s; }
    pn_mesh *meshes = pn_calloc((size_t)nm + 1, sizeof *meshes);
    double *err = pn_calloc(((size_t)nm + 1) * X.nv, sizeof *err);
    pn_render_item *items_ = pn_calloc((size_t)nm + 1, sizeof *items_);
    if (!meshes || !err || !items_) { s = PN_ERR_NOMEM; goto done; }
    int n = 0;
    double cg[3] = {0, 0, 0};
    for (int v = 0; v < G.nv; v++)
        for (int k = 0; k < 3; k++) cg[k] += G.V[3 * v + k] / G.nv;
    items_[n].mesh = &G;
    items_[n].caption = "truth";
    n++;
    for (int i = 0; i < nm; i++) {
        const double *V = ms[i].n_runs ? (which ? ms[i].runs[0].fig_interp : ms[i].runs[0].fig_part) : NULL;
        if (!V) continue;
        pn_mesh *m = &meshes[n];
        m->nv = X.nv; m->nf = X.nf; m->F = X.F;
        m->V = pn_malloc_array((size_t)X.nv * 3, sizeof *m->V);
        if (!m->V) { s = PN_ERR_NOMEM; goto done; }
        double c[3] = {0, 0, 0};
        if (centre)
            for (int v = 0; v < X.nv; v++)
                for (int k = 0; k < 3; k++) c[k] += V[3 * v + k] / X.nv;
        for (int v = 0; v < X.nv; v++) {
            double d2 = 0;
            for (int k = 0; k < 3; k++) {
                m->V[3 * v + k] = centre ? V[3 * v + k] - c[k] + cg[k] : V[3 * v + k];
                double d = m->V[3 * v + k] - G.V[3 * v + k];
                d2 += d * d;
            }
            err[(long)n * X.nv + v] = sqrt(d2);
        }
        items_[n].mesh = m;
        items_[n].vscalar = err + (long)n * X.nv;
        items_[n].caption = ms[i].name;
        n++;
    }
    if (n > 1) {
        pn_render_opts ro;
        pn_render_opts_default(&ro);
        ro.width = ro.height = 260;
        ro.colormap = PN_RENDER_VIRIDIS;
        ro.colorbar_label = "error (mesh units)";
        s = pn_render_grid(path, items_, n, n > 5 ? (n + 1) / 2 : n, &ro);
    }
done:
    for (int i = 0; meshes && i <= nm; i++) pn_free(meshes[i].V);
    pn_free(meshes); pn_free(err); pn_free(items_);
    pn_mesh_free(&X); pn_mesh_free(&G);
    return s;
}
