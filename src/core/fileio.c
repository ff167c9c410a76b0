/* src/core/fileio.c — atomic writes (temporary + rename), bounded whole-file reads, mkdir -p,
 * lock files.
 *
 * The temporary is written through a stdio stream over our own write(2) loop (fopencookie), so
 * that every write the OS sees goes through one function, which the test programs can make fail
 * (pn_test_io_fault, see fileio.h; compiled in with PN_TEST_HOOKS only). */
#define _GNU_SOURCE /* fopencookie */
#include "core/fileio.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#ifdef PN_TEST_HOOKS
/* Test hook (the test programs' build only, Makefile HOOK_SRC): set by tests/test_fault.c. */
int (*pn_test_io_fault)(pn_io_op op, const char *path);

static int injected(pn_io_op op, const char *path) {
    return pn_test_io_fault ? pn_test_io_fault(op, path) : 0;
}
#else
static int injected(pn_io_op op, const char *path) { return 0; }   /* the product: never */
#endif

typedef struct io_cookie {
    int fd;
    int err;             /* first errno of a failed write (0 = none) */
    const char *path;    /* the final path (borrowed from the pn_atomic_file) */
} io_cookie;

static ssize_t cookie_write(void *c, const char *buf, size_t n) {
    io_cookie *k = c;
    size_t done = 0;
    while (done < n) {
        int e = injected(PN_IO_WRITE, k->path);
        ssize_t w;
        if (e) {
            errno = e;
            w = -1;
        } else {
            w = write(k->fd, buf + done, n - done);
        }
        if (w < 0) {
            if (errno == EINTR) continue;
            if (!k->err) k->err = errno;
            /* fopencookie(3): report an error as a short count, never -1 (glibc's fwrite then
             * sets the error flag; -1 makes it read past the caller's buffer) */
            return (ssize_t)done;
        }
        done += (size_t)w;
    }
    return (ssize_t)n;
}

static int cookie_close(void *c) {
    io_cookie *k = c;
    int r = k->fd >= 0 ? close(k->fd) : 0;
    k->fd = -1;
    return r;
}

/* Removes the temporaries "<base>.tmp.<pid>.<n>" beside path that a killed process left: those
 * whose pid no longer runs (kill(pid, 0): ESRCH).  A running writer's, ours included, stay. */
static void sweep_stray_temporaries(const char *path) {
    const char *slash = strrchr(path, '/');
    char dir[4096];
    const char *base = slash ? slash + 1 : path;
    size_t dl = slash ? (size_t)(slash - path) : 0;
    if (dl >= sizeof dir || !*base) return;
    if (slash) snprintf(dir, sizeof dir, "%.*s", (int)(dl ? dl : 1), dl ? path : "/");
    else snprintf(dir, sizeof dir, ".");
    DIR *d = opendir(dir);
    if (!d) return;
    size_t bl = strlen(base);
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        const char *n = e->d_name;
        if (strncmp(n, base, bl) != 0 || strncmp(n + bl, ".tmp.", 5) != 0) continue;
        const char *p = n + bl + 5, *dot = strchr(p, '.');
        if (!dot || dot == p || strspn(p, "0123456789") != (size_t)(dot - p) || !dot[1] ||
            strspn(dot + 1, "0123456789") != strlen(dot + 1))
            continue;
        long pid = strtol(p, NULL, 10);
        if (pid <= 0 || pid == (long)getpid() || kill((pid_t)pid, 0) == 0 || errno != ESRCH) continue;
        char full[8192];
        snprintf(full, sizeof full, "%s/%s", dir, n);
        unlink(full);
    }
    closedir(d);
}

pn_status pn_atomic_open(pn_atomic_file *a, const char *path) {
    static long counter;
    memset(a, 0, sizeof *a);
    size_t n = strlen(path) + 64;
    a->path = pn_strdup(path);
    a->tmp = pn_malloc(n);
    io_cookie *k = pn_calloc(1, sizeof *k);
    a->cookie_ = k;
    if (!a->path || !a->tmp || !k) { pn_atomic_abort(a); return PN_ERR_NOMEM; }
    k->fd = -1;
    k->path = a->path;
    long c = __atomic_add_fetch(&counter, 1, __ATOMIC_RELAXED);
    sweep_stray_temporaries(path);
    snprintf(a->tmp, n, "%s.tmp.%ld.%ld", path, (long)getpid(), c);
    k->fd = open(a->tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (k->fd < 0) {
        pn_status s = PN_FAIL(PN_ERR_IO, "%s: cannot create file: %s", path, strerror(errno));
        pn_free(a->tmp);
        a->tmp = NULL;   /* nothing to remove */
        pn_atomic_abort(a);
        return s;
    }
    cookie_io_functions_t fns = {NULL, cookie_write, NULL, cookie_close};
    a->f = fopencookie(k, "wb", fns);
    if (!a->f) {
        pn_status s = PN_FAIL(PN_ERR_NOMEM, "%s: cannot open a stream: %s", path, strerror(errno));
        pn_atomic_abort(a);
        return s;
    }
    return PN_OK;
}

pn_status pn_atomic_commit(pn_atomic_file *a) {
    pn_status s = PN_OK;
    io_cookie *k = a->cookie_;
    int err = 0, e;
    if (fflush(a->f) != 0 || ferror(a->f)) err = k->err ? k->err : errno ? errno : EIO;
    if (!err) {
        if ((e = injected(PN_IO_FSYNC, a->path)) != 0) err = e;
        else if (fsync(k->fd) != 0) err = errno;
    }
    if (fclose(a->f) != 0 && !err) err = k->err ? k->err : errno;
    a->f = NULL;
    if (err) {
        s = PN_FAIL(PN_ERR_IO, "%s: write failed: %s", a->path, strerror(err));
        remove(a->tmp);
    } else if ((e = injected(PN_IO_RENAME, a->path)) != 0 || rename(a->tmp, a->path) != 0) {
        if (!e) e = errno;
        s = PN_FAIL(PN_ERR_IO, "%s: cannot rename temporary file into place: %s", a->path,
                    strerror(e));
        remove(a->tmp);
    }
    pn_free(k);
    pn_free(a->tmp);
    pn_free(a->path);
    memset(a, 0, sizeof *a);
    return s;
}

void pn_atomic_abort(pn_atomic_file *a) {
    io_cookie *k = a->cookie_;
    if (a->f) fclose(a->f);
    else if (k && k->fd >= 0) close(k->fd);
    if (a->tmp) remove(a->tmp);
    pn_free(k);
    pn_free(a->tmp);
    pn_free(a->path);
    memset(a, 0, sizeof *a);
}

static const char *file_kind(mode_t m) {
    return S_ISDIR(m) ? "a directory" : S_ISFIFO(m) ? "a FIFO" : S_ISSOCK(m) ? "a socket"
         : S_ISCHR(m) ? "a character device" : S_ISBLK(m) ? "a block device" : "not a plain file";
}

pn_status pn_regular_file_check(const char *path) {
    struct stat st;
    if (stat(path, &st) != 0) return PN_FAIL(PN_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    if (!S_ISREG(st.st_mode))
        return PN_FAIL(PN_ERR_IO, "%s: not a regular file (%s)", path, file_kind(st.st_mode));
    return PN_OK;
}

pn_status pn_read_file(const char *path, size_t max_bytes, unsigned char **data, size_t *size) {
    *data = NULL;
    *size = 0;
    /* O_NONBLOCK: opening a FIFO would otherwise wait for a writer forever; the descriptor is
     * checked to be a regular file before a byte is read, then made blocking again */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return PN_FAIL(PN_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return PN_FAIL(PN_ERR_IO, "%s: cannot stat: %s", path, strerror(e));
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return PN_FAIL(PN_ERR_IO, "%s: not a regular file (%s)", path, file_kind(st.st_mode));
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0) fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    FILE *f = fdopen(fd, "rb");
    if (!f) {
        close(fd);
        return PN_FAIL(PN_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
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

/* ---- lock files ----------------------------------------------------------------------------- */

pn_status pn_lock_acquire(pn_lock *l, const char *path, const char *what) {
    l->fd = -1;
    l->path = NULL;
    size_t n = strlen(path) + 6;
    char *lp = pn_malloc(n);
    if (!lp) return PN_ERR_NOMEM;
    snprintf(lp, n, "%s.lock", path);
    for (;;) {
        int fd = open(lp, O_RDWR | O_CREAT | O_CLOEXEC, 0666);
        if (fd < 0) {
            pn_status s =
                PN_FAIL(PN_ERR_IO, "%s: cannot create the lock file: %s", lp, strerror(errno));
            pn_free(lp);
            return s;
        }
        if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
            int e = errno;
            char pid[32] = "";
            ssize_t r = pread(fd, pid, sizeof pid - 1, 0);
            pid[r > 0 ? r : 0] = 0;
            pid[strcspn(pid, "\n")] = 0;
            close(fd);
            pn_status s =
                e == EWOULDBLOCK
                    ? PN_FAIL(PN_ERR_IO, "%s is locked by another process%s%s%s (%s); wait for "
                              "it to finish or choose another path", lp, *pid ? " (pid " : "",
                              pid, *pid ? ")" : "", what)
                    : PN_FAIL(PN_ERR_IO, "%s: cannot lock: %s", lp, strerror(e));
            pn_free(lp);
            return s;
        }
        /* The holder removes the file when it releases: if we locked a file that was removed
         * (or replaced) meanwhile, our lock guards nothing; open the path again. */
        struct stat a, b;
        if (fstat(fd, &a) == 0 && stat(lp, &b) == 0 && a.st_dev == b.st_dev &&
            a.st_ino == b.st_ino) {
            char pid[32];   /* the holder's pid, for the message above (informative) */
            int k = snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
            if (ftruncate(fd, 0) != 0 || pwrite(fd, pid, (size_t)k, 0) != k) { /* informative */ }
            l->fd = fd;
            l->path = lp;
            return PN_OK;
        }
        close(fd);
    }
}

void pn_lock_release(pn_lock *l) {
    if (l->fd >= 0) {
        /* remove while still holding it, so a waiting process never locks a file about to go */
        if (l->path) unlink(l->path);
        close(l->fd);
    }
    pn_free(l->path);
    l->fd = -1;
    l->path = NULL;
}
