/* src/core/error.c — thread-local last-error message, status names, abort for programmer errors. */
#include "core/pn.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PN_ERRMSG_MAX 2048

static _Thread_local char err_msg[PN_ERRMSG_MAX];      /* as read: parameter marks removed */
static _Thread_local char err_marked[PN_ERRMSG_MAX];   /* as written: PN_PARAM marks kept */
static _Thread_local char err_where[256];

/* err_msg = err_marked without its PN_PARAM marks. */
static void unmark(void) {
    size_t j = 0;
    for (size_t i = 0; err_marked[i]; i++)
        if (err_marked[i] != '\036' && err_marked[i] != '\037') err_msg[j++] = err_marked[i];
    err_msg[j] = 0;
}

const char *pn_status_str(pn_status s) {
    switch (s) {
    case PN_OK:          return "ok";
    case PN_ERR_NOMEM:   return "out of memory";
    case PN_ERR_IO:      return "i/o error";
    case PN_ERR_FORMAT:  return "format error";
    case PN_ERR_INVALID: return "invalid input";
    case PN_ERR_NUMERIC: return "numerical failure";
    }
    return "unknown status";
}

const char *pn_last_error(void) { return err_msg; }
const char *pn_last_error_marked(void) { return err_marked; }
const char *pn_last_error_where(void) { return err_where; }
void pn_error_clear(void) { err_msg[0] = 0; err_marked[0] = 0; err_where[0] = 0; }

pn_status pn_fail_at(const char *file, int line, pn_status s, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err_marked, sizeof err_marked, fmt, ap);
    va_end(ap);
    unmark();
    snprintf(err_where, sizeof err_where, "%s:%d", file, line);
    return s;
}

void pn_error_prefix(const char *fmt, ...) {
    char pre[PN_ERRMSG_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(pre, sizeof pre, fmt, ap);
    va_end(ap);
    size_t a = strlen(pre), b = strlen(err_marked);
    if (a >= PN_ERRMSG_MAX) a = PN_ERRMSG_MAX - 1;
    if (a + b >= PN_ERRMSG_MAX) b = PN_ERRMSG_MAX - 1 - a;   /* keep the prefix, cut the tail */
    memmove(err_marked + a, err_marked, b);
    memcpy(err_marked, pre, a);
    err_marked[a + b] = 0;
    unmark();
}

void pn_abort_at(const char *file, int line, const char *fmt, ...) {
    va_list ap;
    fprintf(stderr, "pandas: internal error at %s:%d: ", file, line);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputs("\n(this is a bug in pandas; please report it with the command line that caused it)\n",
          stderr);
    abort();
}
