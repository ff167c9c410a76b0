/* src/core/revision.c — the source revision this library was built from (core/pn.h). */
#include "core/pn.h"

/* The Makefile writes PN_GIT_REV into $(BUILD)/gen/git_rev.h (`git describe --always --dirty`,
 * rewritten only when it changes, so only this file recompiles); builds without it say
 * "unknown". */
#if defined(__has_include)
#if __has_include("git_rev.h")
#include "git_rev.h"
#endif
#endif
#ifndef PN_GIT_REV
#define PN_GIT_REV "unknown"
#endif

const char *pn_git_revision(void) { return PN_GIT_REV; }
