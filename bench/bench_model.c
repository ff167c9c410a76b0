/* bench/bench_model.c — one training step (batch 1 and batch 8 targets of one subject) and one
 * inference from a cached source (encode the new pose + decode), with the paper's configuration,
 * on mh_hand (800 v) and mh_body (2000 v); and the batch-1 step with its peak RSS on mh_body
 * subdivided once at edge midpoints (7994 v, "solo_model_body8k": run in a process of its own so
 * that its peak RSS is its own).  bench/torch_model.py measures the same in PyTorch.
 * Every median is over >= 5 repetitions.  The OpenBLAS kernel in use is printed first. */
#include "bench_util.h"
#include "geom/operators.h"
#include "geom/primitives.h"
#include "model/model.h"

#include <cblas.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

static void print_blas(void) {
    static int done;
    if (done++) return;
    const int par = openblas_get_parallel();
    printf("  openblas: core %s, %d threads, %s build (OPENBLAS_CORETYPE=%s)\n",
           openblas_get_corename(), openblas_get_num_threads(),
           par == 2 ? "OpenMP" : par == 1 ? "pthread" : "sequential",
           getenv("OPENBLAS_CORETYPE") ? getenv("OPENBLAS_CORETYPE") : "(unset)");
}

/* mesh read from `rel` in the shared data, subdivided `subdiv` (0 or 1) times */
static pn_status read_mesh(pn_mesh *m, const char *path, int subdiv) {
    if (!subdiv) return pn_mesh_read(m, path);
    pn_mesh c;
    pn_status s = pn_mesh_read(&c, path);
    if (s != PN_OK) return s;
    s = pn_subdivide_midpoint(m, &c);
    pn_mesh_free(&c);
    return s;
}

typedef struct {
    pn_model       M;
    pn_model_ws    ws;
    pn_mesh        X, Y[8];
    pn_operators   oX, oY[8];
    pn_model_mesh  mX, mY[8];
    const pn_model_mesh *tg[8];
    int            B;
    pn_model_source src;
    pn_real       *Z, z[512];
    double        *V;
    pn_status      s;
} bm;

static void step(void *p) {
    bm *b = p;
    pn_model_losses l;
    pn_params_zero_grad(&b->M.P);
    b->s = pn_model_step(&b->M, &b->ws, &b->mX, b->tg, b->B, NULL, &l);
}

static void infer(void *p) {   /* a new pose: one Enc_D pass, then decoder + solve */
    bm *b = p;
    b->s = pn_model_encode_code(&b->M, &b->ws, &b->src, &b->mY[0], b->z);
    for (int f = 0; b->s == PN_OK && f < b->X.nf; f++)
        memcpy(b->Z + (long)f * b->src.r, b->z, (size_t)b->src.r * sizeof *b->z);
    if (b->s == PN_OK) b->s = pn_model_decode(&b->M, &b->ws, &b->mX, &b->src, b->Z, NULL, b->V, NULL);
}

static void decode_only(void *p) {   /* re-mask / re-mix: decoder + solve */
    bm *b = p;
    b->s = pn_model_decode(&b->M, &b->ws, &b->mX, &b->src, b->Z, NULL, b->V, NULL);
}

static void bm_free(bm *b) {
    pn_free(b->Z);
    pn_free(b->V);
    pn_model_source_free(&b->src);
    pn_model_ws_free(&b->ws);
    for (int i = 0; i < 8; i++) {
        pn_model_mesh_free(&b->mY[i]);
        pn_operators_free(&b->oY[i]);
        pn_mesh_free(&b->Y[i]);
    }
    pn_model_mesh_free(&b->mX);
    pn_operators_free(&b->oX);
    pn_mesh_free(&b->X);
    pn_model_free(&b->M);
}

/* Operators of m: built here, or (fork_build, for the peak-RSS benchmark) built in a child process
 * that writes them to a temporary file which this process then loads, as `pandas train` loads
 * them from its operator cache: the eigensolver's peak is then not this process's (the child's
 * is printed).  Called before any threaded work (fork keeps only the calling thread). */
static pn_status operators_for(pn_operators *op, const pn_mesh *m, const pn_operators_opts *oo,
                               int fork_build) {
    if (!fork_build) return pn_operators_init(op, m, oo);
    char path[256];
    snprintf(path, sizeof path, "%s/pn_bench_ops_%ld.pnops", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp",
             (long)getpid());
    fflush(stdout);
    pid_t pid = fork();
    if (pid < 0) return PN_FAIL(PN_ERR_IO, "fork: %s", strerror(errno));
    if (pid == 0) {
        /* one thread in the child: a forked OpenMP runtime (and the OpenMP OpenBLAS on it) may
         * wait forever for pool threads that do not exist in the child */
        pn_set_threads(1);
        pn_operators o;
        int ok = pn_operators_init(&o, m, oo) == PN_OK && pn_operators_save(&o, path) == PN_OK;
        _exit(ok ? 0 : 1);
    }
    int st = 0;
    if (waitpid(pid, &st, 0) < 0 || !WIFEXITED(st) || WEXITSTATUS(st) != 0) {
        remove(path);
        return PN_FAIL(PN_ERR_IO, "building the operators in a child process failed");
    }
    struct rusage ru;
    getrusage(RUSAGE_CHILDREN, &ru);
    printf("    operators of %d vertices built in a child process (its peak RSS %.1f MiB)\n", m->nv,
           ru.ru_maxrss / 1024.0);
    pn_status s = pn_operators_load(op, m, oo, path);
    remove(path);
    return s;
}

static int profile_reps;   /* > 0: batch-1 steps only, this many (solo_profile_step_*) */
static int profile_decode; /* > 0: no training steps, this many decodes (solo_profile_decode_*) */
static int infer_only;     /* 1: no training steps, the two inference rows only (solo_infer_*) */

static void run_set(pn_bench_ctx *c, const char *set, const char *tmpl, const char *const *poses,
                    const char *key, int subdiv) {
    static bm b;
    print_blas();
    memset(&b, 0, sizeof b);
    char path[4096];
    const char *root = pn_bench_shared_data(tmpl);
    if (!root) return;
    pn_model_config cfg = pn_model_config_default();   /* the paper's configuration */
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = cfg.k_eig;
    if (pn_model_init(&b.M, &cfg, 1) != PN_OK) { pn_bench_fail(c, "model"); return; }
    /* non-zero last layer, so the decoder is not a special case */
    for (int i = 0; i < b.M.P.n; i++)
        if (!strncmp(b.M.P.t[i].name, "decoder.", 8))
            for (long k = 0; k < b.M.P.t[i].numel; k++)
                b.M.P.data[b.M.P.t[i].offset + k] += 1e-3f * (float)((k * 7919) % 13 - 6);
    snprintf(path, sizeof path, "%s", root);
    if (read_mesh(&b.X, path, subdiv) != PN_OK || operators_for(&b.oX, &b.X, &oo, subdiv) != PN_OK ||
        pn_model_mesh_init(&b.mX, &b.M, &b.X, &b.oX) != PN_OK) {
        pn_bench_fail(c, set);
        bm_free(&b);
        return;
    }
    oo.poisson = 0;
    const int npose = subdiv || profile_reps || profile_decode || infer_only ? 1 : 8;
    for (int i = 0; i < npose; i++) {
        const char *p = pn_bench_shared_data(poses[i]);
        if (!p || read_mesh(&b.Y[i], p, subdiv) != PN_OK ||
            operators_for(&b.oY[i], &b.Y[i], &oo, subdiv) != PN_OK ||
            pn_model_mesh_init(&b.mY[i], &b.M, &b.Y[i], &b.oY[i]) != PN_OK) {
            pn_bench_fail(c, poses[i]);
            bm_free(&b);
            return;
        }
        pn_model_mesh_align_signs(&b.mY[i], &b.mX);
        b.tg[i] = &b.mY[i];
    }
    const int nv = b.X.nv, nf = b.X.nf, K = cfg.k_eig;
    printf("    %d vertices, %d faces; peak RSS after the setup %.1f MiB\n", nv, nf, pn_bench_peak_rss_mib());
    const long nnzX = b.oX.gradX.nnz, nnzY = b.oY[0].gradX.nnz;
    /* FLOPs (reference-spec §9): three DiffusionNet passes forward and backward, the decoder
     * (2 x weights per face, x3 for forward + backward), the solves are negligible */
    double dec = 0;
    for (int i = 0; i < b.M.n_lin; i++) dec += 2.0 * b.M.dims[i] * b.M.dims[i + 1] * nf;
    double enc = pn_diffnet_flops(&b.M.enc, nv, nf, K, nnzX, 0) + pn_diffnet_flops(&b.M.enc, nv, nf, K, nnzX, 1);
    double encd = pn_diffnet_flops(&b.M.enc_def, nv, nf, K, nnzY, 0) + pn_diffnet_flops(&b.M.enc_def, nv, nf, K, nnzY, 1);
    char k[96];
    for (int B = 1; B <= npose && !profile_decode && !infer_only; B *= 8) {
        b.B = B;
        if (profile_reps) { /* a warm-up step, then every profiled step's phases */
            step(&b);
            memset(b.ws.tune.phase_s, 0, sizeof b.ws.tune.phase_s);
            b.ws.tune.phase_on = 1;
        }
        double ms = pn_bench_median_ms(step, &b, profile_reps ? profile_reps : B == 1 ? 7 : 5);
        if (profile_reps) { /* the reps + 1 steps pn_bench_median_ms ran (its warm-up too) */
            const int n = profile_reps + 1;
            double tot = 0;
            for (int i = 0; i < PN_MODEL_NPHASE; i++) tot += b.ws.tune.phase_s[i];
            printf("    where a step's time goes (wall clock, mean of %d steps: %.2f ms):\n", n,
                   1e3 * tot / n);
            for (int i = 0; i < PN_MODEL_NPHASE; i++)
                printf("      %-28s %7.2f ms  %5.1f %%\n", pn_model_phase_names[i],
                       1e3 * b.ws.tune.phase_s[i] / n, 100 * b.ws.tune.phase_s[i] / tot);
            b.ws.tune.phase_on = 0;
        }
        if (b.s != PN_OK) { pn_bench_fail(c, "step"); break; }
        double gflop = (enc + encd + B * (encd + 3 * dec)) * 1e-9;
        snprintf(k, sizeof k, "model/train_step_b%d/%s", B, key);
        pn_bench_report(c, k, ms, gflop, pn_bench_peak_rss_mib());
        printf("    %.2f samples/s\n", B / (ms * 1e-3));
    }
    if (subdiv || profile_reps) { bm_free(&b); return; }
    if (pn_model_encode_source(&b.M, &b.ws, &b.mX, &b.src) != PN_OK) { pn_bench_fail(c, "encode"); bm_free(&b); return; }
    b.Z = pn_malloc_array((size_t)nf * b.src.r, sizeof *b.Z);
    b.V = pn_malloc_array((size_t)nv * 3, sizeof *b.V);
    if (profile_decode) {
        infer(&b); /* the codes Z of a new pose */
        double ms = pn_bench_median_ms(decode_only, &b, profile_decode);
        snprintf(k, sizeof k, "model/decode/%s", key);
        pn_bench_report(c, k, ms, dec * 1e-9, 0);
        bm_free(&b);
        return;
    }
    double ms = pn_bench_median_ms(infer, &b, infer_only ? 101 : 11);
    if (b.s != PN_OK) pn_bench_fail(c, "inference");
    snprintf(k, sizeof k, "model/infer_cached_source/%s", key);
    pn_bench_report(c, k, ms, (pn_diffnet_flops(&b.M.enc_def, nv, nf, K, nnzY, 0) + dec) * 1e-9,
                    pn_bench_peak_rss_mib());
    ms = pn_bench_median_ms(decode_only, &b, infer_only ? 201 : 21);
    snprintf(k, sizeof k, "model/decode/%s", key);
    pn_bench_report(c, k, ms, dec * 1e-9, 0);
    if (infer_only) {   /* what the decode returned, to compare builds and thread counts */
        double sum = 0, mx = 0;
        for (long i = 0; i < 3L * nv; i++) {
            sum += b.V[i] * (double)(1 + i % 7);
            mx = fabs(b.V[i]) > mx ? fabs(b.V[i]) : mx;
        }
        printf("    decoded vertices: weighted sum %.12e, max |V| %.9e; code z[0..2] %.9e %.9e "
               "%.9e\n", sum, mx, b.z[0], b.z[1], b.z[2]);
    }
    bm_free(&b);
}

PN_BENCH(model_hand) {
    static const char *poses[8] = {"mh_hand/poses/h01_fist.ply", "mh_hand/poses/h01_point.ply",
        "mh_hand/poses/h01_claw.ply", "mh_hand/poses/h01_hook.ply", "mh_hand/poses/h01_ok.ply",
        "mh_hand/poses/h01_rock.ply", "mh_hand/poses/h01_peace.ply", "mh_hand/poses/h01_three.ply"};
    run_set(b, "hand", "mh_hand/templates/h01_rest.ply", poses, "hand800", 0);
}

PN_BENCH(model_body) {
    static const char *poses[8] = {"mh_body/poses/b01_tpose.ply", "mh_body/poses/b01_benchmark.ply",
        "mh_body/poses/b01_fight01.ply", "mh_body/poses/b01_fight02.ply", "mh_body/poses/b01_fly01.ply",
        "mh_body/poses/b01_gym01.ply", "mh_body/poses/b01_run01.ply", "mh_body/poses/b01_sit01.ply"};
    run_set(b, "body", "mh_body/templates/b01_rest.ply", poses, "body2000", 0);
}

PN_BENCH(solo_model_body8k) {   /* mh_body subdivided once: 7994 vertices, batch 1 + peak RSS */
    static const char *poses[1] = {"mh_body/poses/b01_benchmark.ply"};
    run_set(b, "body8k", "mh_body/templates/b01_rest.ply", poses, "body7994", 1);
}

/* The two inference rows of model_hand / model_body alone (no training steps, one pose): for
 * timing and profiling the latency work (perf record build/pn_bench solo_infer_hand). */
PN_BENCH(solo_infer_hand) {
    static const char *poses[1] = {"mh_hand/poses/h01_fist.ply"};
    infer_only = 1;
    run_set(b, "hand", "mh_hand/templates/h01_rest.ply", poses, "hand800", 0);
    infer_only = 0;
}

PN_BENCH(solo_infer_body) {
    static const char *poses[1] = {"mh_body/poses/b01_tpose.ply"};
    infer_only = 1;
    run_set(b, "body", "mh_body/templates/b01_rest.ply", poses, "body2000", 0);
    infer_only = 0;
}

/* For profiles (perf record build/pn_bench solo_profile_decode_hand): 400 decodes, hand. */
PN_BENCH(solo_profile_decode_hand) {
    static const char *poses[1] = {"mh_hand/poses/h01_fist.ply"};
    profile_decode = 400;
    run_set(b, "hand", "mh_hand/templates/h01_rest.ply", poses, "hand800_profile", 0);
    profile_decode = 0;
}

/* For profiles (perf record build/pn_bench solo_profile_step_hand): PN_PROFILE_REPS batch-1
 * steps (default 40; at least 1), hand, with the wall-clock time of each phase of the step
 * (pn_model_ws.tune.phase_on) printed after them. */
PN_BENCH(solo_profile_step_hand) {
    static const char *poses[1] = {"mh_hand/poses/h01_fist.ply"};
    const char *e = getenv("PN_PROFILE_REPS");
    profile_reps = e && atoi(e) > 0 ? atoi(e) : 40;
    run_set(b, "hand", "mh_hand/templates/h01_rest.ply", poses, "hand800_profile", 0);
    profile_reps = 0;
}
