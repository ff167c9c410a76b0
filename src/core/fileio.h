/* src/core/fileio.h — atomic file writing, whole-file reading, little-endian byte helpers.
 *
 * Atomic write: pn_atomic_open creates "<path>.tmp.<pid>.<n>" in the destination's folder;
 * pn_atomic_commit flushes, fsyncs, closes and renames it over <path> (atomic on POSIX), so
 * readers see either the old file or the whole new one — never a half file, even if the process
 * is killed.  pn_atomic_abort closes and removes the temporary.  Two processes writing the same
 * path each use their own temporary; the last rename wins and both results are complete.
 * A process killed mid-write leaves its temporary; the next pn_atomic_open of the same path
 * removes every "<path>.tmp.<pid>.<n>" whose pid no longer runs (a running writer's stay).
 *
 * Reading: pn_read_file opens without blocking and refuses anything but a regular file (a FIFO,
 * a socket, a device, a directory: "X: not a regular file (a FIFO)") before reading a byte, so a
 * FIFO given as any input is an error, never a hang.
 */
#ifndef PN_CORE_FILEIO_H
#define PN_CORE_FILEIO_H

#include "core/pn.h"
#include <stdio.h>

typedef struct pn_atomic_file {
    FILE *f;      /* write here */
    char *tmp;    /* temporary path (owned) */
    char *path;   /* final path (owned) */
    void *cookie_;/* internal: the descriptor behind f */
} pn_atomic_file;

pn_status pn_atomic_open(pn_atomic_file *a, const char *path);
/* Flushes, checks every write, fsyncs, closes, renames.  On failure (PN_ERR_IO, the message
 * names the final path and the system's reason: "out.ply: write failed: No space left on
 * device") the temporary is removed and the previous file at path is untouched.  The struct is
 * released either way. */
pn_status pn_atomic_commit(pn_atomic_file *a);
/* Closes and removes the temporary; safe on a zeroed struct. */
void pn_atomic_abort(pn_atomic_file *a);

/* Reads a whole file into a new buffer (*data, *size; a NUL is appended after the last byte, not
 * counted in size).  Files over max_bytes are refused with PN_ERR_FORMAT.  Free with pn_free. */
pn_status pn_read_file(const char *path, size_t max_bytes, unsigned char **data, size_t *size);
/* PN_OK when path names a regular file (following links), else PN_ERR_IO "X: not a regular file
 * (a FIFO)" / "X: cannot open: ...": for inputs a library opens itself (HDF5), before it does. */
pn_status pn_regular_file_check(const char *path);

/* Little-endian load/store of fixed-width values (alignment-free). */
static inline uint32_t pn_le32(const unsigned char *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline uint64_t pn_le64(const unsigned char *p) {
    return (uint64_t)pn_le32(p) | (uint64_t)pn_le32(p + 4) << 32;
}
static inline void pn_put_le32(unsigned char *p, uint32_t v) {
    p[0] = (unsigned char)v; p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16); p[3] = (unsigned char)(v >> 24);
}
static inline void pn_put_le64(unsigned char *p, uint64_t v) {
    pn_put_le32(p, (uint32_t)v); pn_put_le32(p + 4, (uint32_t)(v >> 32));
}

/* Creates a directory and its parents (mkdir -p); existing directories are fine. */
pn_status pn_mkdir_p(const char *path);

/* Fault injection, a test hook: compiled in with PN_TEST_HOOKS only (the test programs' build of
 * the files in the Makefile's HOOK_SRC; the product has none).  The atomic-file layer then asks
 *     pn_test_io_fault(op, path)   (when the test program has set it)
 * before each write(2) of a temporary, before its fsync and before the rename (path = the final
 * path); a non-zero return is taken as that call failing with that errno (ENOSPC, EIO)
 * (tests/test_fault.c). */
typedef enum pn_io_op { PN_IO_WRITE = 0, PN_IO_FSYNC = 1, PN_IO_RENAME = 2 } pn_io_op;
#ifdef PN_TEST_HOOKS
extern int (*pn_test_io_fault)(pn_io_op op, const char *path);
#endif

/* Lock files.  pn_lock_acquire takes an exclusive advisory lock (flock) on "<path>.lock",
 * creating it (and writing the holder's pid into it, for messages).  The lock belongs to the
 * open descriptor, so it ends when the process ends however it ends: a lock file left by a
 * killed process is stale and simply locked again (never trusted by its existence).  When
 * another process holds it: PN_ERR_IO, "OUT.lock is locked by another process (pid 123)
 * (<what>); wait for it to finish or choose another path".  pn_lock_release unlocks and removes
 * the file; safe on a lock that failed or was released. */
typedef struct pn_lock {
    int   fd;     /* -1 when not held */
    char *path;   /* "<path>.lock" (owned) */
} pn_lock;
pn_status pn_lock_acquire(pn_lock *l, const char *path, const char *what);
void pn_lock_release(pn_lock *l);

#endif
