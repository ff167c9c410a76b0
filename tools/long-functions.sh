#!/bin/sh
# tools/long-functions.sh [LIMIT] — lists the library's functions longer than LIMIT lines (120):
# a function starts at a line "type name(" in column 0 (its signature may go on) and ends at the
# next "}" in column 0.
limit=${1:-120}
cd "$(dirname "$0")/.." || exit 2
for f in $(find src -name '*.c' ! -path 'src/cli/*' | sort); do
    awk -v f="$f" -v lim="$limit" '
        /^[a-zA-Z_].*\(/ && !/;[ \t]*$/ && !/^(typedef|struct|enum|static const|#)/ && !start { name = $0; start = NR; next }
        /^\}/ && start { n = NR - start + 1; if (n > lim) printf "%5d  %s:%d  %s\n", n, f, start, name; start = 0 }
    ' "$f"
done
