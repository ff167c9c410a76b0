/* tests/test_render_cli.c — `pandas render` end to end (needs PN_PANDAS, which `make test` sets):
 * a strip with a mask and an error map has the documented size and shows the mask colour only in
 * the masked panel; a GIF is written; usage errors exit 2 and data errors exit 1 with one line
 * naming the file.
 */
#include "test_util.h"
#include "core/npy.h"
#include "render/render.h"

#include <stdlib.h>
#include <string.h>

static int run(pn_test_ctx *t, const char *args, char *out, size_t n) {
    char cmd[8448];
    snprintf(cmd, sizeof cmd, "%s render %s", getenv("PN_PANDAS"), args);
    return pn_test_run(t, cmd, out, n);
}

static int lines_of(const char *s) {
    int n = 0;
    for (; *s; s++) n += *s == '\n';
    return n;
}

PN_TEST(render, cli_end_to_end) {
    if (!getenv("PN_PANDAS")) { pn_test_skip(t, "PN_PANDAS not set (make test sets it)"); return; }
    pn_mesh a, b;   /* a tetrahedron, and the same with its apex raised */
    CHECK_OK(t, pn_mesh_alloc(&a, 4, 4, 0));
    const double V[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
    const int32_t F[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
    memcpy(a.V, V, sizeof V);
    memcpy(a.F, F, sizeof F);
    CHECK_OK(t, pn_mesh_copy(&b, &a));
    b.V[11] = 1.5;
    char pa[512], pb[512], pm[512], po[512], pg[512], pbad[512], args[8192], out[4096];
    snprintf(pa, sizeof pa, "%s", pn_test_tmp_path(t, "a.ply"));
    snprintf(pb, sizeof pb, "%s", pn_test_tmp_path(t, "b.ply"));
    snprintf(pm, sizeof pm, "%s", pn_test_tmp_path(t, "mask.npy"));
    snprintf(po, sizeof po, "%s", pn_test_tmp_path(t, "fig.png"));
    snprintf(pg, sizeof pg, "%s", pn_test_tmp_path(t, "seq.gif"));
    snprintf(pbad, sizeof pbad, "%s", pn_test_tmp_path(t, "bad.npy"));
    CHECK_OK(t, pn_mesh_write(&a, pa, NULL, NULL));
    CHECK_OK(t, pn_mesh_write(&b, pb, NULL, NULL));
    int32_t sel[1] = {3}, badsel[1] = {9};   /* face 3 (normal (1,1,1)) faces the default camera */
    int64_t shape[1] = {1};
    CHECK_OK(t, pn_npy_write(pm, PN_NPY_INT32, sel, 1, shape));
    CHECK_OK(t, pn_npy_write(pbad, PN_NPY_INT32, badsel, 1, shape));

    snprintf(args, sizeof args, "%s %s %s --mask %s --mask-panels 3 --mask-color ff0000 --unlit "
             "--ssaa 1 --error-to %s --field-panels 2 --size 64x48 --out %s", pa, pb, pa, pm, pa, po);
    int rc = run(t, args, out, sizeof out);
    CHECK(t, rc == 0, "render strip: rc %d, output:\n%s", rc, out);
    pn_image im;
    CHECK_OK(t, pn_image_read_png(&im, po));
    if (im.rgba) {
        CHECK(t, im.h == 48 + 28 && im.w > 3 * 64, "figure is %d x %d, want (192 + bar) x 76", im.w, im.h);
        int red[3] = {0, 0, 0};
        for (int j = 0; j < 48; j++)
            for (int i = 0; i < 192; i++) {
                const uint8_t *c = im.rgba + 4 * ((size_t)j * im.w + i);
                red[i / 64] += c[0] == 255 && c[1] == 0 && c[2] == 0;
            }
        CHECK(t, red[0] == 0 && red[1] == 0 && red[2] > 50, "mask-colour pixels per panel: %d %d %d",
              red[0], red[1], red[2]);
    }
    pn_image_free(&im);
    snprintf(args, sizeof args, "%s %s --out %s --delay 5 --size 40x40", pa, pb, pg);
    rc = run(t, args, out, sizeof out);
    FILE *f = fopen(pg, "rb");
    char magic[6] = {0};
    CHECK(t, rc == 0 && f && fread(magic, 1, 6, f) == 6 && !memcmp(magic, "GIF89a", 6), "GIF: rc %d\n%s", rc, out);
    if (f) fclose(f);

    const char *usage[] = {"%s", "%s --out x.png --size 3x3", "%s --out x.png --frobnicate",
                           "%s --out x.jpg", "%s --out x.png --mask-panels 7 --mask %s"};
    for (int k = 0; k < 5; k++) {
        snprintf(args, sizeof args, usage[k], pa, pm);
        rc = run(t, args, out, sizeof out);
        CHECK(t, rc == 2 && strstr(out, "try 'pandas render --help'"), "usage error %d: rc %d\n%s", k, rc, out);
    }
    snprintf(args, sizeof args, "%s --mask %s --out %s", pa, pbad, po);
    rc = run(t, args, out, sizeof out);
    CHECK(t, rc == 1 && lines_of(out) == 1 && !strncmp(out, "pandas: ", 8) && strstr(out, "bad.npy"),
          "bad mask: one line naming the file, exit 1; got rc %d:\n%s", rc, out);
    snprintf(args, sizeof args, "%s/missing.ply --out %s", pn_test_tmpdir(t), po);
    rc = run(t, args, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "missing.ply"), "missing mesh: rc %d\n%s", rc, out);
    rc = run(t, "--help", out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "--error-to") && strstr(out, "Examples"), "--help: rc %d", rc);
    pn_mesh_free(&a);
    pn_mesh_free(&b);
}
