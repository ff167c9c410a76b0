/* src/core/progress.h — progress reporting for long work, on stderr.
 *
 * On a terminal: one self-overwriting bar with count, rate and ETA, redrawn at most 10 times a
 * second.  Otherwise (logs, CI): a plain line at most every `PN_PROGRESS_LINE_SECONDS` seconds and
 * one at the end.  Silenced entirely when the environment variable PANDAS_QUIET is set or when
 * pn_progress_set_quiet(1) was called.  This is the one place outside src/cli that writes to a
 * stream, and it writes only to stderr.
 */
#ifndef PN_CORE_PROGRESS_H
#define PN_CORE_PROGRESS_H

#include <stdio.h>

#define PN_PROGRESS_LINE_SECONDS 5.0

typedef struct pn_progress {
    char   label[64];
    long   total;        /* <= 0: unknown total (no ETA) */
    long   done;
    double t_start, t_last;
    int    tty;
    int    quiet;
    int    drawn;        /* a bar is on screen (needs a newline at the end) */
    FILE  *out;          /* stderr (tests may point it elsewhere and set tty) */
} pn_progress;

void pn_progress_set_quiet(int quiet);
void pn_progress_init(pn_progress *p, const char *label, long total);
/* Sets the count to done; extra (may be NULL) is shown after the rate, e.g. "loss 1.2e-3". */
void pn_progress_update(pn_progress *p, long done, const char *extra);
/* Prints the final line (count, elapsed time, rate). */
void pn_progress_finish(pn_progress *p, const char *extra);

#endif
