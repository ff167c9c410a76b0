/* src/core/progress.c — a bar with rate/ETA on a TTY, a line every few seconds otherwise. */
#include "core/progress.h"
#include "core/pn.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int global_quiet = -1;

void pn_progress_set_quiet(int quiet) { global_quiet = quiet; }

static int is_quiet(void) {
    if (global_quiet >= 0) return global_quiet;
    return getenv("PANDAS_QUIET") != NULL;
}

void pn_progress_init(pn_progress *p, const char *label, long total) {
    memset(p, 0, sizeof *p);
    snprintf(p->label, sizeof p->label, "%s", label);
    p->total = total;
    p->t_start = p->t_last = pn_now();
    p->tty = isatty(2);
    p->out = stderr;
    p->quiet = is_quiet();
}

static void fmt_time(char *buf, size_t n, double s) {
    if (s < 0 || s > 1e7) { snprintf(buf, n, "?"); return; }
    int t = (int)(s + 0.5);
    if (t >= 3600) snprintf(buf, n, "%dh%02dm", t / 3600, (t / 60) % 60);
    else if (t >= 60) snprintf(buf, n, "%dm%02ds", t / 60, t % 60);
    else snprintf(buf, n, "%.1fs", s);
}

static void draw(pn_progress *p, const char *extra, int final) {
    double el = pn_now() - p->t_start;
    double rate = el > 0 ? (double)p->done / el : 0;
    char eta[32] = "", elapsed[32];
    fmt_time(elapsed, sizeof elapsed, el);
    if (p->total > 0 && !final && rate > 0) {
        char t[24];
        fmt_time(t, sizeof t, (double)(p->total - p->done) / rate);
        snprintf(eta, sizeof eta, " ETA %s", t);
    }
    char count[64];
    if (p->total > 0) snprintf(count, sizeof count, "%ld/%ld", p->done, p->total);
    else snprintf(count, sizeof count, "%ld", p->done);
    if (p->tty) {
        char bar[31] = "";
        if (p->total > 0) {
            int w = (int)(30.0 * (double)p->done / (double)p->total);
            if (w > 30) w = 30;
            for (int i = 0; i < 30; i++) bar[i] = i < w ? '#' : '-';
            bar[30] = 0;
        }
        fprintf(p->out, "\r%s [%s] %s  %.3g/s  %s%s%s%s\033[K", p->label, bar, count, rate,
                elapsed, eta, extra ? "  " : "", extra ? extra : "");
        p->drawn = 1;
        if (final) { fputc('\n', p->out); p->drawn = 0; }
    } else {
        fprintf(p->out, "%s: %s  %.3g/s  %s%s%s%s\n", p->label, count, rate, elapsed, eta,
                extra ? "  " : "", extra ? extra : "");
    }
    fflush(p->out);
}

void pn_progress_update(pn_progress *p, long done, const char *extra) {
    p->done = done;
    if (p->quiet) return;
    double now = pn_now();
    double gap = p->tty ? 0.1 : PN_PROGRESS_LINE_SECONDS;
    if (now - p->t_last < gap) return;
    p->t_last = now;
    draw(p, extra, 0);
}

void pn_progress_finish(pn_progress *p, const char *extra) {
    if (p->quiet) return;
    draw(p, extra, 1);
}
