/* src/cli/cmd_prepare.c — `pandas prepare DIR-or-FILES`: build the operator bundles of a dataset
 * into the operator cache, skipping what is cached, with N worker processes and a progress bar.
 *
 * Workers are processes (fork), not threads: ARPACK is not reentrant, so threads would serialise
 * on the eigensolver.  Worker r takes jobs r, r + N, r + 2N, ... and reports each finished job
 * on a pipe; the parent draws the progress and the summary.  The cache's atomic writes make
 * concurrent workers (and concurrent `prepare` runs) safe. */
#include "cli/cli.h"
#include "data/dataset.h"
#include "geom/operators.h"
#include "mesh/mesh.h"

#include "core/fileio.h"
#include "core/progress.h"

#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static const char description[] =
    "Builds the per-mesh operator bundle (cotan Laplacian, mass, K eigenpairs, tangent gradients,\n"
    "frames; see `pandas info ops`) of every mesh and stores it in the operator cache, so training\n"
    "and inference start without recomputing them.  Bundles already cached (same vertex and face\n"
    "bytes, same K and options, same format version) are skipped; invalid cache files (corrupt,\n"
    "truncated, stale) are rebuilt.\n";

static const char notes[] =
    "Prints a progress bar on a terminal (plain lines otherwise; none with PANDAS_QUIET) and a\n"
    "summary: meshes built, already cached, failed, time, cache folder.\n"
    "Exit status: 0 when every bundle is in the cache, 1 when some failed (each failure is\n"
    "printed with the file and the cause), 2 for bad usage.\n";

static const char outputs[] =
    "  one file <key>.pnops per bundle in the cache folder (docs/formats.md)\n";

/* One mesh to prepare: a dataset item or a plain file path. */
typedef struct job {
    const pn_dataset *ds;
    const pn_dataset_item *item;
    const char *path;
} job;

typedef struct joblist {
    job *j;
    int n, cap;
    pn_dataset *ds; /* opened datasets (owned) */
    int nds;
    char **paths; /* owned plain paths */
    int npaths;
} joblist;

static int push(joblist *L, job j) {
    if (L->n == L->cap) {
        int cap = L->cap ? 2 * L->cap : 64;
        job *p = pn_realloc(L->j, (size_t)cap * sizeof *p);
        if (!p) return 0;
        L->j = p;
        L->cap = cap;
    }
    L->j[L->n++] = j;
    return 1;
}

static int is_mesh_name(const char *s) {
    size_t l = strlen(s);
    if (s[0] == '.' || l < 5) return 0;
    const char *e = s + l - 4;
    return !strcasecmp(e, ".ply") || !strcasecmp(e, ".obj");
}

static int by_str(const void *a, const void *b) {
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static pn_status add_arg(joblist *L, const char *arg, int ndirs_max) {
    struct stat st;
    if (stat(arg, &st) != 0) return PN_FAIL(PN_ERR_IO, "%s: %s", arg, strerror(errno));
    if (!S_ISDIR(st.st_mode)) {
        return push(L, (job){NULL, NULL, arg}) ? PN_OK : PN_ERR_NOMEM;
    }
    char probe[4096];
    snprintf(probe, sizeof probe, "%s/dataset.json", arg);
    int has_manifest = stat(probe, &st) == 0;
    snprintf(probe, sizeof probe, "%s/templates", arg);
    if (has_manifest || (stat(probe, &st) == 0 && S_ISDIR(st.st_mode))) {
        PN_ASSERT(L->nds < ndirs_max);
        pn_dataset *d = &L->ds[L->nds];
        pn_status s = pn_dataset_open(d, arg, NULL);
        if (s != PN_OK) return s;
        L->nds++;
        for (int i = 0; i < d->n_subjects; i++) {
            if (!push(L, (job){d, &d->subjects[i].tmpl, NULL})) return PN_ERR_NOMEM;
            for (int k = 0; k < d->subjects[i].n_targets; k++)
                if (!push(L, (job){d, &d->subjects[i].targets[k], NULL})) return PN_ERR_NOMEM;
        }
        return PN_OK;
    }
    DIR *dh = opendir(arg); /* plain folder of meshes, sorted by name */
    if (!dh) return PN_FAIL(PN_ERR_IO, "%s: %s", arg, strerror(errno));
    struct dirent *e;
    int first = L->npaths;
    while ((e = readdir(dh))) {
        if (!is_mesh_name(e->d_name)) continue;
        char **p = pn_realloc(L->paths, ((size_t)L->npaths + 1) * sizeof *p);
        if (!p) {
            closedir(dh);
            return PN_ERR_NOMEM;
        }
        L->paths = p;
        size_t n = strlen(arg) + strlen(e->d_name) + 2;
        if (!(L->paths[L->npaths] = pn_malloc(n))) {
            closedir(dh);
            return PN_ERR_NOMEM;
        }
        snprintf(L->paths[L->npaths++], n, "%s/%s", arg, e->d_name);
    }
    closedir(dh);
    qsort(L->paths + first, (size_t)(L->npaths - first), sizeof *L->paths, by_str);
    if (L->npaths == first) return PN_FAIL(PN_ERR_INVALID, "%s: no .ply or .obj files", arg);
    for (int i = first; i < L->npaths; i++)
        if (!push(L, (job){NULL, NULL, L->paths[i]})) return PN_ERR_NOMEM;
    return PN_OK;
}

static void joblist_free(joblist *L) {
    for (int i = 0; i < L->nds; i++) pn_dataset_free(&L->ds[i]);
    pn_free(L->ds);
    for (int i = 0; i < L->npaths; i++) pn_free(L->paths[i]);
    pn_free(L->paths);
    pn_free(L->j);
    memset(L, 0, sizeof *L);
}

/* Result of one job, as sent on the pipe. */
typedef struct result {
    int job;
    int code; /* 0 built, 1 cached, 2 failed */
} result;

static void job_name(const job *j, char *buf, size_t n) {
    if (j->path)
        snprintf(buf, n, "%s", j->path);
    else if (pn_dataset_item_path(j->ds, j->item, buf, n) != PN_OK)
        snprintf(buf, n, "%s", j->item->name);
}

static int run_job(const job *j, const pn_operators_opts *o, const char *dir, int force) {
    pn_mesh m;
    char name[4096];
    job_name(j, name, sizeof name);
    pn_status s = j->path ? pn_mesh_read(&m, j->path) : pn_dataset_item_read(j->ds, j->item, &m);
    if (s != PN_OK) {
        cli_fail();
        return 2;
    }
    if (force) { /* remove the cached file first so load_or_build rebuilds */
        char file[4200];
        if (pn_operators_cache_path(file, sizeof file, dir, pn_operators_key(&m, o)) == PN_OK)
            unlink(file);
    }
    pn_operators op;
    int loaded = 0;
    s = pn_operators_load_or_build(&op, &m, o, dir, &loaded);
    pn_mesh_free(&m);
    if (s != PN_OK) {
        pn_error_prefix("%s: ", name);
        cli_fail();
        return 2;
    }
    pn_operators_free(&op);
    return loaded ? 1 : 0;
}

int pn_cmd_prepare(int argc, char **argv) {
    const char *cache = NULL;
    int force = 0;
    long threads = sysconf(_SC_NPROCESSORS_ONLN);
    if (threads < 1) threads = 1;
    cli_list inputs = {0};
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    const cli_option t[] = {
        {"DIR-or-FILE...", CLI_LIST, &inputs, NULL, "dataset folders (templates/ + poses/ or expressions/, or\n"
         "a dataset.json: every template and target), plain folders (their\n"
         ".ply/.obj files) or mesh files (PLY/OBJ)", .flags = CLI_REQ},
        {"--cache", CLI_STR, &cache, "DIR", "cache folder",
         .def = "$PANDAS_CACHE, else $XDG_CACHE_HOME/pandas/ops, else ~/.cache/pandas/ops"},
        {"--k-eig", CLI_INT, &o.K, "K", "eigenpairs per mesh (as the reference k_eig)", .lo = 1, .hi = 100000},
        {"-k", CLI_INT, &o.K, "K", "short for --k-eig", .flags = CLI_HIDDEN, .lo = 1, .hi = 100000},
        {"--threads", CLI_LONG, &threads, "N", "worker processes, each with one BLAS thread", .lo = 1,
         .hi = 256, .def = "the number of CPUs"},
        {"--force", CLI_FLAG, &force, NULL, "rebuild and rewrite even bundles that are cached", .set = 1},
        {0}};
    const cli_command cmd = {"prepare", "prepare DIR-or-FILE... [--cache DIR] [--k-eig K] [--threads N] [--force]",
        description, t, notes, outputs,
        "  pandas prepare ../shared/data/mh_hand\n"
        "  pandas prepare meshes/*.ply --cache /tmp/ops --k-eig 32 --threads 2\n"};
    int rc;
    if (!cli_parse(&cmd, argc, argv, &rc)) { cli_list_free(&inputs); return rc; }
    const int nargs = inputs.n;
    char dir[4096];
    if (cache)
        snprintf(dir, sizeof dir, "%s", cache);
    else if (pn_operators_cache_dir_default(dir, sizeof dir) != PN_OK) {
        cli_list_free(&inputs);
        return cli_fail();
    }
    if (pn_mkdir_p(dir) != PN_OK) { cli_list_free(&inputs); return cli_fail(); }
    joblist L = {0};
    L.ds = pn_calloc((size_t)nargs, sizeof *L.ds);
    if (!L.ds) { cli_list_free(&inputs); return cli_fail(); }
    for (int i = 0; i < nargs; i++)
        if (add_arg(&L, inputs.v[i].val, nargs) != PN_OK) {
            joblist_free(&L);
            cli_list_free(&inputs);
            return cli_fail();
        }
    cli_list_free(&inputs);
    if (threads > L.n) threads = L.n > 0 ? L.n : 1;
    /* One BLAS thread per process: ARPACK's matrix-vector products are too small to gain from
     * threads, and on a busy machine OpenBLAS threads waiting for each other cost 10x. */
    pn_set_threads(1);

    const double t0 = pn_now();
    int counts[3] = {0, 0, 0};
    pn_progress pr;
    pn_progress_init(&pr, "prepare", L.n);
    if (threads == 1) {
        for (int k = 0; k < L.n; k++) {
            counts[run_job(&L.j[k], &o, dir, force)]++;
            pn_progress_update(&pr, k + 1, NULL);
        }
    } else {
        int fd[2];
        if (pipe(fd) != 0) {
            joblist_free(&L);
            return cli_fail();
        }
        fflush(stdout);
        fflush(stderr);
        pid_t *pids = pn_calloc((size_t)threads, sizeof *pids);
        int started = 0;
        for (int r = 0; r < threads && pids; r++) {
            pid_t pid = fork();
            if (pid == 0) { /* worker */
                close(fd[0]);
                for (int k = r; k < L.n; k += (int)threads) {
                    result res = {k, run_job(&L.j[k], &o, dir, force)};
                    if (write(fd[1], &res, sizeof res) != (ssize_t)sizeof res) _exit(3);
                }
                _exit(0);
            }
            if (pid < 0) break;
            pids[started++] = pid;
        }
        close(fd[1]);
        int done = 0;
        result res;
        while (done < L.n && read(fd[0], &res, sizeof res) == (ssize_t)sizeof res) {
            if (res.code >= 0 && res.code <= 2) counts[res.code]++;
            pn_progress_update(&pr, ++done, NULL);
        }
        close(fd[0]);
        for (int r = 0; r < started; r++) waitpid(pids[r], NULL, 0);
        counts[2] += L.n - done; /* jobs of a worker that died or could not start */
        pn_free(pids);
    }
    char extra[128];
    snprintf(extra, sizeof extra, "%d built, %d cached, %d failed", counts[0], counts[1],
             counts[2]);
    pn_progress_finish(&pr, extra);
    printf("prepared %d meshes in %.1f s: %d built, %d already cached, %d failed; cache %s\n", L.n,
           pn_now() - t0, counts[0], counts[1], counts[2], dir);
    joblist_free(&L);
    return counts[2] ? 1 : 0;
}
