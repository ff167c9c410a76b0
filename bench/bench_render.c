/* bench/bench_render.c — software rendering throughput: one 480 x 480 panel of a hand (800 v) and
 * a body (2000 v), 3 x 3 supersampling, smooth shading, and a 5-panel strip with a heat map.
 * No PyTorch counterpart (the reference code has no renderer); times are medians of 9 runs. */
#include "bench_util.h"
#include "render/render.h"

#include <string.h>

typedef struct job { pn_render_item items[5]; int n; pn_render_opts o; pn_render_camera cam; int grid; } job;

static void run_job(void *arg) {
    job *j = arg;
    pn_image im;
    if (j->grid) pn_render_grid_image(&im, j->items, j->n, j->n, &j->o);
    else pn_render_scene(&im, j->items, j->n, &j->cam, &j->o, 0, 1, NULL, NULL);
    pn_image_free(&im);
}

static void one(pn_bench_ctx *b, const char *rel, const char *key, int up_axis, double az) {
    const char *path = pn_bench_shared_data(rel);
    if (!path) return;
    pn_mesh m;
    if (pn_mesh_read(&m, path) != PN_OK) { pn_bench_fail(b, rel); return; }
    job j;
    memset(&j, 0, sizeof j);
    pn_render_opts_default(&j.o);
    j.o.up_axis = up_axis;
    j.o.azimuth_deg = az;
    j.items[0].mesh = &m;
    j.n = 1;
    pn_render_camera_fit(&j.cam, j.items, 1, &j.o, j.o.width, j.o.height);
    double ms = pn_bench_median_ms(run_job, &j, 9);
    pn_bench_report(b, key, ms, 0, pn_bench_peak_rss_mib());
    if (up_axis == 0) {   /* the 5-panel strip with a distance heat map, as the figures use */
        double *d = pn_malloc((size_t)m.nv * sizeof *d);
        if (!d) { pn_mesh_free(&m); pn_bench_fail(b, "alloc"); return; }
        for (int i = 0; i < m.nv; i++) d[i] = m.V[3 * i];
        for (int k = 0; k < 5; k++) j.items[k] = (pn_render_item){.mesh = &m, .vscalar = d, .caption = "panel"};
        j.n = 5;
        j.grid = 1;
        j.o.width = 200;
        j.o.height = 260;
        ms = pn_bench_median_ms(run_job, &j, 9);
        pn_bench_report(b, "render/hand_strip5_200x260", ms, 0, pn_bench_peak_rss_mib());
        pn_free(d);
    }
    pn_mesh_free(&m);
}

PN_BENCH(render_panels) {
    one(b, "mh_hand/templates/h01_rest.ply", "render/hand_480_ss3", 0, 90);
    one(b, "mh_body/templates/b01_rest.ply", "render/body_480_ss3", 1, 0);
}
