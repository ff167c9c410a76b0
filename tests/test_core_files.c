/* tests/test_core_files.c — inputs that are not regular files and temporaries left by a killed
 * writer (src/core/fileio.c): a FIFO given as a mesh, a model, a mask or any file is a clear
 * error at once (each read runs in a child process that is killed after 10 s: a hang fails the
 * test instead of hanging it), as is a directory; the next atomic write of a path removes the
 * "<path>.tmp.<pid>.<n>" of a dead process and keeps a running writer's and unrelated names.
 */
#include "test_util.h"

#include "core/fileio.h"
#include "mesh/mesh.h"
#include "model/model_io.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

enum { READ_FILE, READ_MESH, READ_MODEL };

/* Runs reader `what` on path in a child: 0 = it failed with "not a regular file" in the message,
 * 1 = it succeeded or failed otherwise, 2 = it was still running after 10 s (killed). */
static int read_in_child(int what, const char *path) {
    pid_t pid = fork();
    if (pid == 0) {
        pn_status st;
        if (what == READ_FILE) {
            unsigned char *d;
            size_t n;
            st = pn_read_file(path, 1 << 20, &d, &n);
        } else if (what == READ_MESH) {
            pn_mesh m;
            st = pn_mesh_read(&m, path);
        } else {
            pn_model M;
            st = pn_model_load(&M, path, NULL);
        }
        _exit(st != PN_OK && strstr(pn_last_error(), "not a regular file") ? 0 : 1);
    }
    if (pid < 0) return 1;
    for (int i = 0; i < 1000; i++) {
        int status;
        if (waitpid(pid, &status, WNOHANG) == pid)
            return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
    }
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
    return 2;
}

PN_TEST(core, fifo_and_directory_inputs_refused) {
    char fifo[1200], dir[1200];
    snprintf(fifo, sizeof fifo, "%s/in.ply", pn_test_tmpdir(t));
    snprintf(dir, sizeof dir, "%s/adir.ply", pn_test_tmpdir(t));
    CHECK(t, mkfifo(fifo, 0600) == 0, "mkfifo: %s", strerror(errno));
    CHECK(t, mkdir(dir, 0700) == 0, "mkdir: %s", strerror(errno));
    static const char *names[] = {"pn_read_file", "pn_mesh_read", "pn_model_load"};
    for (int w = READ_FILE; w <= READ_MODEL; w++) {
        int rc = read_in_child(w, fifo);
        CHECK(t, rc == 0, "%s on a FIFO: %s", names[w], rc == 2 ? "hangs" : "no clear error");
        rc = read_in_child(w, dir);
        CHECK(t, rc == 0, "%s on a directory: %s", names[w], rc == 2 ? "hangs" : "no clear error");
    }
    unsigned char *d;
    size_t n;
    pn_status st = pn_read_file(dir, 1 << 20, &d, &n);
    CHECK(t, st == PN_ERR_IO && strstr(pn_last_error(), "adir.ply: not a regular file (a directory)"),
          "message: %s", pn_last_error());
}

static int exists(const char *p) {
    struct stat sb;
    return stat(p, &sb) == 0;
}

static void touch(const char *p) {
    FILE *f = fopen(p, "wb");
    if (f) {
        fputs("partial", f);
        fclose(f);
    }
}

PN_TEST(core, stray_temporaries_swept) {
    char path[1200], dead[1300], live[1300], other[1300], otherpath[1300];
    snprintf(path, sizeof path, "%s/model.safetensors", pn_test_tmpdir(t));
    pid_t child = fork();   /* a pid that no longer runs: a child that has exited and been reaped */
    if (child == 0) _exit(0);
    waitpid(child, NULL, 0);
    snprintf(dead, sizeof dead, "%s.tmp.%ld.3", path, (long)child);
    snprintf(live, sizeof live, "%s.tmp.%ld.99", path, (long)getpid());
    snprintf(other, sizeof other, "%s.tmp.notapid", path);
    snprintf(otherpath, sizeof otherpath, "%s/model.safetensors2.tmp.%ld.1", pn_test_tmpdir(t),
             (long)child);
    touch(dead);
    touch(live);
    touch(other);
    touch(otherpath);
    pn_atomic_file a;
    CHECK_OK(t, pn_atomic_open(&a, path));
    fputs("whole", a.f);
    CHECK_OK(t, pn_atomic_commit(&a));
    CHECK(t, !exists(dead), "the dead writer's temporary %s is still there", dead);
    CHECK(t, exists(live), "a running writer's temporary was removed");
    CHECK(t, exists(other) && exists(otherpath), "an unrelated name was removed");
    CHECK(t, exists(path), "the file itself is missing");
}
