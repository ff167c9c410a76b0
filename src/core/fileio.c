/* src/core/fileio.c — atomic writes (temporary + rename), bounded whole-file reads, mkdir -p. */
#include "core/fileio.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

pn_status pn_atomic_open(pn_atomic_file *a, const char *path) {
    static long counter;
    memset(a, 0, sizeof *a);
    size_t n = strlen(path) + 64;
    a->path = pn_strdup(path);
    a->tmp = pn_malloc(n);
    if (!a->path || !a->tmp) { pn_atomic_abort(a); return PN_ERR_NOMEM; }
    long k = __atomic_add_fetch(&counter, 1, __ATOMIC_RELAXED);
    snprintf(a->tmp, n, "%s.tmp.%ld.%ld", path, (long)getpid(), k);
    a->f = fopen(a->tmp, "wb");
    if (!a->f) {
        pn_status s = PN_FAIL(PN_ERR_IO, "%s: cannot create file: %s", path, strerror(errno));
        pn_free(a->tmp); pn_free(a->path);
        memset(a, 0, sizeof *a);
        return s;
    }
    return PN_OK;
}

pn_status pn_atomic_commit(pn_atomic_file *a) {
    pn_status s = PN_OK;
    int bad = ferror(a->f) || fflush(a->f) != 0 || fsync(fileno(a->f)) != 0;
    int err = errno;
    if (fclose(a->f) != 0 && !bad) { bad = 1; err = errno; }
    a->f = NULL;
    if (bad) {
        s = PN_FAIL(PN_ERR_IO, "%s: write failed: %s", a->path, strerror(err));
        remove(a->tmp);
    } else if (rename(a->tmp, a->path) != 0) {
        s = PN_FAIL(PN_ERR_IO, "%s: cannot rename temporary file into place: %s", a->path,
                    strerror(errno));
        remove(a->tmp);
    }
    pn_free(a->tmp);
    pn_free(a->path);
    memset(a, 0, sizeof *a);
    return s;
}

void pn_atomic_abort(pn_atomic_file *a) {
    if (a->f) fclose(a->f);
    if (a->tmp) remove(a->tmp);
    pn_free(a->tmp);
    pn_free(a->path);
    memset(a, 0, sizeof *a);
}

pn_status pn_read_file(const char *path, size_t max_bytes, unsigned char **data, size_t *size) {
    *data = NULL;
    *size = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return PN_FAIL(PN_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        fclose(f);
        return PN_FAIL(PN_ERR_IO, "%s: not a regular file", path);
    }
    if ((unsigned long long)st.st_size > max_bytes) {
        fclose(f);
        return PN_FAIL(PN_ERR_FORMAT, "%s: file is %lld bytes, over the limit of %zu", path,
                       (long long)st.st_size, max_bytes);
    }
    size_t n = (size_t)st.st_size;
    unsigned char *buf = pn_malloc(n + 1);
    if (!buf) { fclose(f); return PN_ERR_NOMEM; }
    size_t got = fread(buf, 1, n, f);
    int err = ferror(f);
    fclose(f);
    if (err || got != n) {
        pn_free(buf);
        return PN_FAIL(PN_ERR_IO, "%s: read failed (%zu of %zu bytes)", path, got, n);
    }
    buf[n] = 0;
    *data = buf;
    *size = n;
    return PN_OK;
}

pn_status pn_mkdir_p(const char *path) {
    char buf[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf) return PN_FAIL(PN_ERR_INVALID, "bad directory path '%s'", path);
    memcpy(buf, path, n + 1);
    for (size_t i = 1; i <= n; i++) {
        if (buf[i] == '/' || buf[i] == 0) {
            char c = buf[i];
            buf[i] = 0;
            if (mkdir(buf, 0777) != 0 && errno != EEXIST)
                return PN_FAIL(PN_ERR_IO, "%s: cannot create directory: %s", buf, strerror(errno));
            buf[i] = c;
        }
    }
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISDIR(st.st_mode))
        return PN_FAIL(PN_ERR_IO, "%s: exists and is not a directory", path);
    return PN_OK;
}
