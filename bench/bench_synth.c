/* bench/bench_synth.c — time of the synthetic generator: one hand and one body template surface
 * (polygonise + remesh + checks), and the default hand dataset written to a temporary folder.
 * Keys: synth/hand_surface, synth/body_surface, synth/hand_default_set (one run: it writes 385
 * files, so its time includes the fsync of each).
 */
#include "bench_util.h"
#include "synth/synth.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef struct {
    pn_synth_kind kind;
    int nv;
    pn_status s;
} surf_arg;

static void surf(void *p) {
    surf_arg *a = p;
    pn_synth_identity id;
    pn_synth_identity_make(&id, pn_synth_skeleton_get(a->kind), 1, 0);
    pn_mesh m;
    a->s = pn_synth_surface(&m, &id, a->nv, 0, NULL);
    pn_mesh_free(&m);
}

PN_BENCH(synth) {
    surf_arg h = {PN_SYNTH_HAND, 1000, PN_OK}, bd = {PN_SYNTH_BODY, 2000, PN_OK};
    double ms = pn_bench_median_ms(surf, &h, 3);
    if (h.s) {
        pn_bench_fail(b, "hand surface");
        return;
    }
    pn_bench_report(b, "synth/hand_surface", ms, 0, pn_bench_peak_rss_mib());
    ms = pn_bench_median_ms(surf, &bd, 3);
    if (bd.s) {
        pn_bench_fail(b, "body surface");
        return;
    }
    pn_bench_report(b, "synth/body_surface", ms, 0, pn_bench_peak_rss_mib());
    char dir[] = "/tmp/pn_bench_synth.XXXXXX";
    if (!mkdtemp(dir)) {
        pn_bench_fail(b, "mkdtemp");
        return;
    }
    pn_synth_config c;
    pn_synth_config_default(&c, PN_SYNTH_HAND);
    double t0 = pn_now();
    pn_status s = pn_synth_generate(&c, dir);
    double t1 = pn_now();
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "bench synth: could not remove %s\n", dir);
    if (s) {
        pn_bench_fail(b, "hand default set");
        return;
    }
    pn_bench_report(b, "synth/hand_default_set", 1e3 * (t1 - t0), 0, pn_bench_peak_rss_mib());
}
