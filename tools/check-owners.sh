#!/bin/sh
# tools/check-owners.sh — fails when a rule with one owner (docs/design.md "Style") gets a second
# one in src/.  Run by `make test`.
#   - thread counts: omp_set_num_threads / openblas_set_num_threads in src/core/threads.c only
#     (core/pn.h "threads", include/pandas.h "Threads");
#   - test hooks: one mechanism, code under #ifdef PN_TEST_HOOKS in a file of the Makefile's
#     HOOK_SRC (test builds only): no weak symbol, no PANDAS_TEST_* variable or pn_test_* hook
#     outside such a block, no PN_TEST_HOOKS in a file HOOK_SRC leaves out;
#   - the version: one literal, PANDAS_VERSION_STRING of include/pandas.h (core/pn.h derives
#     PN_VERSION_STRING from it).
cd "$(dirname "$0")/.." || exit 2
bad=0
say() { echo "owners: $*"; bad=1; }

for f in $(grep -rl 'omp_set_num_threads\|openblas_set_num_threads' src); do
    [ "$f" = src/core/threads.c ] || say "$f sets a thread count (only src/core/threads.c does)"
done

hook_src=$(sed -n 's/^HOOK_SRC *:= *//p' Makefile)
for f in $(grep -rl '__attribute__((weak))\|#pragma weak' src); do
    say "$f declares a weak symbol (test hooks are PN_TEST_HOOKS code, Makefile HOOK_SRC)"
done
for f in $(grep -rl 'PN_TEST_HOOKS' src --include='*.c'); do
    case " $hook_src " in
    *" $f "*) ;;
    *) say "$f has PN_TEST_HOOKS code but is not in the Makefile's HOOK_SRC" ;;
    esac
done
for f in $(find src -name '*.[ch]' | sort); do
    awk -v f="$f" '
        /^[ \t]*#[ \t]*if/ { d++; hook[d] = ($0 ~ /PN_TEST_HOOKS/); next }
        /^[ \t]*#[ \t]*else/ { if (d) hook[d] = !hook[d]; next }
        /^[ \t]*#[ \t]*endif/ { if (d) d--; next }
        /^[ \t]*(\/\*|\*|\/\/)/ { next }
        /PANDAS_TEST_|pn_test_/ {
            inside = 0
            for (i = 1; i <= d; i++) if (hook[i]) inside = 1
            if (!inside) { printf "owners: %s:%d: a test hook outside #ifdef PN_TEST_HOOKS\n", f, NR; bad = 1 }
        }
        END { exit bad }
    ' "$f" || bad=1
done

for f in $(grep -rl '#define [A-Z_]*VERSION_STRING "' src include); do
    [ "$f" = include/pandas.h ] || say "$f defines a version string (only include/pandas.h does)"
done

[ $bad = 0 ] && echo "owners: thread counts (core/threads.c), test hooks (PN_TEST_HOOKS in HOOK_SRC), the version (include/pandas.h): one owner each"
exit $bad
