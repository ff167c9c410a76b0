/* src/core/npy.h — NumPy .npy arrays: read (v1/v2/v3, either endianness, C or Fortran order,
 * converted to the dtype the caller asks for) and write (v1.0 little-endian, C order).
 *
 * Format: "\x93NUMPY", major, minor, header length (uint16 LE for v1, uint32 LE for v2/v3), an
 * ASCII Python dict {'descr': '<i4', 'fortran_order': False, 'shape': (n, m), } padded with
 * spaces and '\n' so that the data starts at a multiple of 64 bytes, then the raw elements.
 * Shape legend: ndim <= PN_NPY_MAX_DIMS axes, n = product of the shape (1 for a 0-d array).
 *
 * Face masks are read by edit/mask.h (pn_mask_read), the one mask reader.
 */
#ifndef PN_CORE_NPY_H
#define PN_CORE_NPY_H

#include "core/pn.h"

#define PN_NPY_MAX_DIMS 8
/* Largest .npy file the reader accepts (bytes). */
#define PN_NPY_MAX_FILE_BYTES ((size_t)4 << 30)

typedef enum pn_npy_dtype {
    PN_NPY_AS_STORED = 0,   /* only as a request to the readers: keep the file's dtype */
    PN_NPY_BOOL,            /* '|b1', stored as uint8 0/1 */
    PN_NPY_INT8, PN_NPY_UINT8, PN_NPY_INT16, PN_NPY_UINT16,
    PN_NPY_INT32, PN_NPY_UINT32, PN_NPY_INT64, PN_NPY_UINT64,
    PN_NPY_FLOAT32, PN_NPY_FLOAT64,
} pn_npy_dtype;

typedef struct pn_npy {
    pn_npy_dtype dtype;                /* dtype of data (never PN_NPY_AS_STORED) */
    int          ndim;
    int64_t      shape[PN_NPY_MAX_DIMS];
    int64_t      n;                    /* number of elements */
    void        *data;                 /* n elements, C order, native endianness (owned) */
} pn_npy;

/* Bytes per element of a dtype (1 for BOOL). */
size_t pn_npy_dtype_size(pn_npy_dtype t);
/* NumPy-style name ("int32", "float64", "bool", ...). */
const char *pn_npy_dtype_name(pn_npy_dtype t);

/* Parses an .npy image held in memory (name is used in messages) into *a, converting every
 * element to `want` (PN_NPY_AS_STORED keeps the stored dtype).  Conversions are checked: to an
 * integer dtype, floating values must be integral and every value must fit ("x.npy: element 7
 * is 3.5, not an integer"); to bool, values must be 0 or 1; integer -> float is exact up to 2^53
 * (float64) / 2^24 (float32) and rounded beyond.  Fortran-order arrays are returned in C order.
 * Structured dtypes, object arrays and byte strings are refused (PN_ERR_FORMAT).  On failure *a
 * is zeroed.  Free with pn_npy_free. */
pn_status pn_npy_parse(pn_npy *a, const char *name, const unsigned char *bytes, size_t size,
                       pn_npy_dtype want);
/* pn_npy_parse on the whole file at path (PN_ERR_IO when it cannot be read). */
pn_status pn_npy_read(pn_npy *a, const char *path, pn_npy_dtype want);
/* Shorthands: the data is then int32_t* / double* / float* / uint8_t*. */
pn_status pn_npy_read_int32(pn_npy *a, const char *path);
pn_status pn_npy_read_double(pn_npy *a, const char *path);
pn_status pn_npy_read_float(pn_npy *a, const char *path);
pn_status pn_npy_read_uint8(pn_npy *a, const char *path);
void pn_npy_free(pn_npy *a);

/* Writes data (n = product of shape elements of dtype, C order, native endianness) as a v1.0
 * .npy file, little-endian (v2.0 when the header would exceed 65535 bytes, which only a huge ndim
 * could cause).  Any dtype but PN_NPY_AS_STORED.  ndim 0 writes a scalar (one element).  Written
 * under a temporary name and renamed.  Fails with PN_ERR_IO naming the path. */
pn_status pn_npy_write(const char *path, pn_npy_dtype dtype, const void *data, int ndim,
                       const int64_t *shape);

#endif
