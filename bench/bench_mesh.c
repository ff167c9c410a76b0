/* bench/bench_mesh.c — mesh I/O throughput: reading and writing the shared data meshes. */
#include "bench_util.h"
#include "mesh/mesh.h"

#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

typedef struct { const char *path; const char *out; pn_mesh m; pn_status s; } io_arg;

static void read_once(void *p) {
    io_arg *a = p;
    pn_mesh m;
    a->s = pn_mesh_read(&m, a->path);
    pn_mesh_free(&m);
}
static void write_once(void *p) {
    io_arg *a = p;
    a->s = pn_mesh_write(&a->m, a->out, NULL, NULL);
}

PN_BENCH(mesh_io) {
    const char *rels[] = {"mh_hand/templates/h01_rest.ply", "mh_body/templates/b01_rest.ply",
                          "ict_face/templates/f01_neutral.ply"};
    const char *keys[] = {"mesh/read_ply/hand800", "mesh/read_ply/body2000",
                          "mesh/read_ply/face2800"};
    for (int i = 0; i < 3; i++) {
        const char *p = pn_bench_shared_data(rels[i]);
        if (!p) continue;
        char path[4096], out[64];
        snprintf(path, sizeof path, "%s", p);
        snprintf(out, sizeof out, "/tmp/pn_bench_mesh_%d.ply", (int)getpid());
        io_arg a = {path, out, {0}, PN_OK};
        double ms = pn_bench_median_ms(read_once, &a, 21);
        if (a.s != PN_OK) { pn_bench_fail(b, "read"); continue; }
        pn_bench_report(b, keys[i], ms, 0, pn_bench_peak_rss_mib());
        if (pn_mesh_read(&a.m, path) != PN_OK) { pn_bench_fail(b, "read"); continue; }
        char wkey[64];
        snprintf(wkey, sizeof wkey, "mesh/write_ply/%s", keys[i] + 14);
        ms = pn_bench_median_ms(write_once, &a, 21);
        if (a.s != PN_OK) pn_bench_fail(b, "write");
        else pn_bench_report(b, wkey, ms, 0, 0);
        pn_mesh_free(&a.m);
        remove(out);
    }
}
