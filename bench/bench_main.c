/* bench/bench_main.c — runs the registered benchmarks (see bench_util.h). */
#include "bench_util.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

typedef struct { const char *name; pn_bench_fn fn; } entry;
static entry *reg;
static int nreg, capreg;

void pn_bench_register(const char *name, pn_bench_fn fn) {
    if (nreg == capreg) {
        capreg = capreg ? 2 * capreg : 32;
        reg = realloc(reg, (size_t)capreg * sizeof *reg);
        if (!reg) { perror("pn_bench"); exit(2); }
    }
    reg[nreg++] = (entry){name, fn};
}

static int cmp_entry(const void *a, const void *b) {
    return strcmp(((const entry *)a)->name, ((const entry *)b)->name);
}
static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* CPU time of the whole process (all threads), seconds. */
static double cpu_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static double median(double *t, int n) {
    qsort(t, (size_t)n, sizeof *t, cmp_double);
    return n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

static double last_cpu_ms = 0;

double pn_bench_median_ms(void (*fn)(void *), void *arg, int reps) {
    if (reps < 1) reps = 1;
    double *t = malloc(2 * (size_t)reps * sizeof *t), *u = t + reps;
    if (!t) return -1;
    fn(arg);
    for (int i = 0; i < reps; i++) {
        double t0 = pn_now(), c0 = cpu_now();
        fn(arg);
        u[i] = 1e3 * (cpu_now() - c0);
        t[i] = 1e3 * (pn_now() - t0);
    }
    double med = median(t, reps);
    last_cpu_ms = median(u, reps);
    free(t);
    return med;
}

double pn_bench_last_cpu_ms(void) { return last_cpu_ms; }

double pn_bench_peak_rss_mib(void) {
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return (double)ru.ru_maxrss / 1024.0;
}

void pn_bench_report(pn_bench_ctx *b, const char *key, double median_ms, double gflop,
                     double peak_mib) {
    printf("  %-40s %10.3f ms", key, median_ms);
    if (last_cpu_ms > 0) printf("  (cpu %.3f ms)", last_cpu_ms);
    last_cpu_ms = 0;
    if (gflop > 0) printf("  %8.2f GFLOP/s", gflop / (median_ms * 1e-3));
    if (peak_mib > 0) printf("  peak %7.1f MiB", peak_mib);
    printf("\nRESULT %s %.6f %.6f %.3f\n", key, median_ms, gflop, peak_mib);
    fflush(stdout);
    (void)b;
}

const char *pn_bench_shared_data(const char *rel) {
    static char buf[4096];
    const char *root = getenv("PN_SHARED_DATA");
    snprintf(buf, sizeof buf, "%s/%s", root ? root : "../shared/data", rel);
    if (access(buf, R_OK) != 0) {
        printf("  (skipped: %s not found; set PN_SHARED_DATA)\n", buf);
        return NULL;
    }
    return buf;
}

void pn_bench_fail(pn_bench_ctx *b, const char *what) {
    printf("  FAILED %s: %s\n", what, pn_last_error());
    b->failed = 1;
}

int main(int argc, char **argv) {
    qsort(reg, (size_t)nreg, sizeof *reg, cmp_entry);
    int failed = 0;
    for (int i = 0; i < nreg; i++) {
        /* "solo_" benchmarks run only when named (a process of their own: peak RSS) */
        int match = argc < 2 && strncmp(reg[i].name, "solo_", 5) != 0;
        for (int p = 1; p < argc && !match; p++)
            match = !strncmp(reg[i].name, argv[p], strlen(argv[p]));
        if (!match) continue;
        printf("%s\n", reg[i].name);
        pn_bench_ctx b = {.name = reg[i].name};
        reg[i].fn(&b);
        failed |= b.failed;
    }
    free(reg);
    return failed;
}
