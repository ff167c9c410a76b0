/* tests/test_geom_cli.c — `pandas prepare` and `pandas info ops` end to end (needs PN_PANDAS,
 * which `make test` sets): prepare builds then skips; a corrupted cache file is rebuilt; info ops
 * --json reports the bundle loaded from the cache with K eigenvalues; usage errors exit 2, an
 * unreadable mesh exits 1 naming the file. */
#include "test_util.h"

#include "core/fileio.h"
#include "geom/operators.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"

#include <stdlib.h>
#include <string.h>

static int run(pn_test_ctx *t, const char *args, char *out, size_t n) {
    char cmd[8400];
    snprintf(cmd, sizeof cmd, "%s %s", getenv("PN_PANDAS"), args);
    return pn_test_run(t, cmd, out, n);
}

PN_TEST(geom, cli_prepare_info_ops) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char meshes[512], cache[512], args[8000], out[65536];
    snprintf(meshes, sizeof meshes, "%s", pn_test_tmp_path(t, "meshes"));
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    CHECK_OK(t, pn_mkdir_p(meshes));
    pn_mesh a, b;
    CHECK_OK(t, pn_icosphere(&a, 2, 1.0));
    CHECK_OK(t, pn_mesh_copy(&b, &a));
    for (int k = 0; k < 3 * b.nv; k++) b.V[k] *= 1 + 0.1 * b.V[k];
    char pa[600], pb[600];
    snprintf(pa, sizeof pa, "%s/s01_a.ply", meshes);
    snprintf(pb, sizeof pb, "%s/s01_b.ply", meshes);
    CHECK_OK(t, pn_mesh_write(&a, pa, NULL, NULL));
    CHECK_OK(t, pn_mesh_write(&b, pb, NULL, NULL));

    snprintf(args, sizeof args, "prepare %s --cache %s -k 8 --threads 2", meshes, cache);
    CHECK(t, run(t, args, out, sizeof out) == 0, "prepare: %s", out);
    CHECK(t, strstr(out, "2 built, 0 already cached, 0 failed") != NULL, "first run builds: %s",
          out);
    CHECK(t, run(t, args, out, sizeof out) == 0 && strstr(out, "0 built, 2 already cached") != NULL,
          "second run skips: %s", out);

    /* corrupt a's cache file: the next prepare rebuilds exactly that one */
    pn_mesh ra; /* the key hashes the mesh as read back (float32 coordinates) */
    CHECK_OK(t, pn_mesh_read(&ra, pa));
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    o.K = 8;
    char file[2048];
    CHECK_OK(t, pn_operators_cache_path(file, sizeof file, cache, pn_operators_key(&ra, &o)));
    unsigned char *data;
    size_t size;
    CHECK_OK(t, pn_read_file(file, 1 << 30, &data, &size));
    data[size - 3] ^= 1;
    pn_test_write_file(t, file, data, size);
    pn_free(data);
    CHECK(t, run(t, args, out, sizeof out) == 0 && strstr(out, "1 built, 1 already cached") != NULL,
          "corrupted cache file rebuilt: %s", out);

    snprintf(args, sizeof args, "info ops %s --cache %s -k 8 --json", pa, cache);
    CHECK(t, run(t, args, out, sizeof out) == 0, "info ops: %s", out);
    CHECK(t,
          strstr(out, "\"from_cache\": true") && strstr(out, "\"vertices\": 162") &&
              strstr(out, "\"eigenvalues\": [0, "),
          "info ops --json: %s", out);
    snprintf(args, sizeof args, "info ops %s --no-cache -k 8", pa);
    CHECK(t,
          run(t, args, out, sizeof out) == 0 && strstr(out, "dense LAPACK") &&
              strstr(out, "eigenvalues"),
          "info ops text (162 vertices: dense): %s", out);

    /* two processes filling the same cache entry at once: both succeed, the file is valid */
    char cache2[600];
    snprintf(cache2, sizeof cache2, "%s2", cache);
    snprintf(
        args, sizeof args,
        "info ops %s --cache %s -k 8 > /dev/null & %s info ops %s --cache %s -k 8 > /dev/null; "
        "r=$?; wait $! && [ $r = 0 ]",
        pb, cache2, getenv("PN_PANDAS"), pb, cache2);
    CHECK(t, run(t, args, out, sizeof out) == 0, "concurrent fill: %s", out);
    pn_mesh rb;
    CHECK_OK(t, pn_mesh_read(&rb, pb));
    CHECK_OK(t, pn_operators_cache_path(file, sizeof file, cache2, pn_operators_key(&rb, &o)));
    pn_operators op;
    CHECK_OK(t, pn_operators_load(&op, &rb, &o, file));
    pn_operators_free(&op);
    pn_mesh_free(&rb);

    snprintf(args, sizeof args, "prepare %s -k 0", meshes);
    CHECK(t, run(t, args, out, sizeof out) == 2, "bad -k is a usage error: %s", out);
    snprintf(args, sizeof args, "info ops %s/missing.ply --no-cache", meshes);
    CHECK(t, run(t, args, out, sizeof out) == 1 && strstr(out, "missing.ply"), "missing file: %s",
          out);
    pn_mesh_free(&a);
    pn_mesh_free(&b);
    pn_mesh_free(&ra);
}
