/* tests/test_data_npy.c — .npy reader/writer: round trips, endianness, Fortran order, checked
 * conversions, face masks, malformed files.  Fixture bytes are built here by hand from the
 * format definition (numpy itself is not needed). */
#include "test_util.h"
#include "core/npy.h"
#include "core/fileio.h"

#include <string.h>

/* Builds an .npy image: v1.0 header with the given dict (padded to 64) followed by data. */
static size_t make_npy(unsigned char *out, const char *dict, const void *data, size_t n) {
    size_t len = strlen(dict), total = (10 + len + 1 + 63) / 64 * 64;
    memcpy(out, "\x93NUMPY\x01\x00", 8);
    out[8] = (unsigned char)((total - 10) & 255);
    out[9] = (unsigned char)((total - 10) >> 8);
    memcpy(out + 10, dict, len);
    memset(out + 10 + len, ' ', total - 10 - len - 1);
    out[total - 1] = '\n';
    memcpy(out + total, data, n);
    return total + n;
}

PN_TEST(data, npy_roundtrip) {
    const int32_t lab[5] = {0, 3, -7, 2147483647, 5};
    const double xy[6] = {1.5, -2.25, 3.0, 1e300, -0.0, 7.125};
    const float f[3] = {0.5f, 1e-30f, -3.0f};
    const uint8_t u[4] = {0, 255, 1, 7};
    const char *p1 = pn_test_tmp_path(t, "a.npy");
    CHECK_OK(t, pn_npy_write(p1, PN_NPY_INT32, lab, 1, (int64_t[]){5}));
    pn_npy a;
    CHECK_OK(t, pn_npy_read_int32(&a, p1));
    CHECK(t, a.ndim == 1 && a.shape[0] == 5 && a.n == 5 && a.dtype == PN_NPY_INT32, "shape");
    CHECK(t, a.data && !memcmp(a.data, lab, sizeof lab), "int32 values");
    pn_npy_free(&a);
    CHECK_OK(t, pn_npy_read_double(&a, p1));          /* int32 -> float64 is exact */
    CHECK(t, ((double *)a.data)[2] == -7.0 && ((double *)a.data)[3] == 2147483647.0, "as double");
    pn_npy_free(&a);
    CHECK_FAILS(t, pn_npy_read_uint8(&a, p1), PN_ERR_FORMAT, "element 2 is -7, out of the range of uint8");

    const char *p2 = pn_test_tmp_path(t, "b.npy");
    CHECK_OK(t, pn_npy_write(p2, PN_NPY_FLOAT64, xy, 2, (int64_t[]){2, 3}));
    CHECK_OK(t, pn_npy_read(&a, p2, PN_NPY_AS_STORED));
    CHECK(t, a.ndim == 2 && a.shape[0] == 2 && a.shape[1] == 3 && a.dtype == PN_NPY_FLOAT64, "2-D");
    if (a.data) check_close(t, "float64", a.data, xy, 6, 0, 0);
    pn_npy_free(&a);

    const char *p3 = pn_test_tmp_path(t, "c.npy");
    CHECK_OK(t, pn_npy_write(p3, PN_NPY_FLOAT32, f, 1, (int64_t[]){3}));
    CHECK_OK(t, pn_npy_read_float(&a, p3));
    CHECK(t, a.data && !memcmp(a.data, f, sizeof f), "float32 values");
    pn_npy_free(&a);
    CHECK_FAILS(t, pn_npy_read_int32(&a, p3), PN_ERR_FORMAT, "element 0 is 0.5, not an integer");

    const char *p4 = pn_test_tmp_path(t, "d.npy");
    CHECK_OK(t, pn_npy_write(p4, PN_NPY_UINT8, u, 2, (int64_t[]){2, 2}));
    CHECK_OK(t, pn_npy_read_int32(&a, p4));
    CHECK(t, a.data && ((int32_t *)a.data)[1] == 255 && ((int32_t *)a.data)[3] == 7, "uint8 -> int32");
    pn_npy_free(&a);

    /* Header bytes exactly as numpy 1.24 np.save writes them: data aligned to 64, 21 - 1 spaces of
     * growth room for the first axis, header length 118 (checked against numpy once). */
    unsigned char *img;
    size_t sz;
    CHECK_OK(t, pn_read_file(p1, 1 << 20, &img, &sz));
    const char *want = "{'descr': '<i4', 'fortran_order': False, 'shape': (5,), }";
    CHECK(t, sz == 128 + 20 && img[6] == 1 && img[7] == 0 && img[8] == 118 && img[9] == 0,
          "header length: size %zu, hlen %d", sz, img[8]);
    CHECK(t, !memcmp(img + 10, want, strlen(want)) && img[127] == '\n' && img[126] == ' ',
          "header text");
    pn_free(img);
    /* scalar (0-d) */
    const char *p5 = pn_test_tmp_path(t, "e.npy");
    CHECK_OK(t, pn_npy_write(p5, PN_NPY_FLOAT64, xy, 0, NULL));
    CHECK_OK(t, pn_npy_read_double(&a, p5));
    CHECK(t, a.ndim == 0 && a.n == 1 && ((double *)a.data)[0] == 1.5, "scalar");
    pn_npy_free(&a);
}

PN_TEST(data, npy_endian_fortran_bool) {
    unsigned char buf[512];
    /* big-endian int32 [1, -2, 65536] */
    const unsigned char be[12] = {0, 0, 0, 1, 255, 255, 255, 254, 0, 1, 0, 0};
    size_t n = make_npy(buf, "{'descr': '>i4', 'fortran_order': False, 'shape': (3,), }", be, 12);
    pn_npy a;
    CHECK_OK(t, pn_npy_parse(&a, "be.npy", buf, n, PN_NPY_INT32));
    const int32_t *v = a.data;
    CHECK(t, v && v[0] == 1 && v[1] == -2 && v[2] == 65536, "big-endian int32: %d %d %d",
          v ? v[0] : 0, v ? v[1] : 0, v ? v[2] : 0);
    pn_npy_free(&a);
    /* Fortran-order 2 x 3 float64: file holds columns; C order must be rows 0 1 2 / 10 11 12 */
    const double fcol[6] = {0, 10, 1, 11, 2, 12};
    const double want[6] = {0, 1, 2, 10, 11, 12};
    n = make_npy(buf, "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }", fcol, 48);
    CHECK_OK(t, pn_npy_parse(&a, "f.npy", buf, n, PN_NPY_FLOAT64));
    if (a.data) check_close(t, "fortran -> C order", a.data, want, 6, 0, 0);
    pn_npy_free(&a);
    /* bool and int64 -> int32 */
    const unsigned char b[4] = {1, 0, 0, 1};
    n = make_npy(buf, "{'descr': '|b1', 'fortran_order': False, 'shape': (4,), }", b, 4);
    CHECK_OK(t, pn_npy_parse(&a, "b.npy", buf, n, PN_NPY_INT32));
    v = a.data;
    CHECK(t, v && v[0] == 1 && v[1] == 0 && v[3] == 1, "bool -> int32");
    pn_npy_free(&a);
    const int64_t big[2] = {5, (int64_t)1 << 40};
    n = make_npy(buf, "{'descr': '<i8', 'fortran_order': False, 'shape': (2,), }", big, 16);
    CHECK_FAILS(t, pn_npy_parse(&a, "i8.npy", buf, n, PN_NPY_INT32), PN_ERR_FORMAT,
                "i8.npy: element 1 is 1099511627776, out of the range of int32");
    CHECK(t, a.data == NULL && a.n == 0, "zeroed after failure");
    /* malformed */
    CHECK_FAILS(t, pn_npy_parse(&a, "x.npy", (const unsigned char *)"PK\3\4xxxxxxxx", 12, 0),
                PN_ERR_FORMAT, "x.npy: not an .npy file");
    n = make_npy(buf, "{'descr': '<f8', 'fortran_order': False, 'shape': (4,), }", fcol, 24);
    CHECK_FAILS(t, pn_npy_parse(&a, "t.npy", buf, n, 0), PN_ERR_FORMAT, "truncated data");
    n = make_npy(buf, "{'descr': [('a', '<i4')], 'fortran_order': False, 'shape': (1,), }", be, 4);
    CHECK_FAILS(t, pn_npy_parse(&a, "s.npy", buf, n, 0), PN_ERR_FORMAT, "structured");
    n = make_npy(buf, "{'descr': '<c16', 'fortran_order': False, 'shape': (1,), }", fcol, 16);
    CHECK_FAILS(t, pn_npy_parse(&a, "c.npy", buf, n, 0), PN_ERR_FORMAT, "'<c16' is not supported");
    CHECK_FAILS(t, pn_npy_read(&a, pn_test_tmp_path(t, "missing.npy"), 0), PN_ERR_IO, "missing.npy");
}
