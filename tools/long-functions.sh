#!/bin/sh
# tools/long-functions.sh [LIMIT [FILE_LIMIT]] — the size limits of src/ (docs/design.md "Style"):
# lists every source or header over FILE_LIMIT lines (700) and every function over LIMIT lines
# (120), the command's (src/cli/) included, and exits 1 when it lists any.  Run by `make test`.
# A function starts at a line "type name(" in column 0 (its signature may go on) and ends at the
# next "}" in column 0.
#
# ALLOWED: functions over the limit in files that are being rewritten by their owners at the
# time of issue 24's consolidation; listed as "allowed", they do not fail the check.  Each entry
# is "FILE:FUNCTION"; remove it when the function is split.
ALLOWED=""
limit=${1:-120}
file_limit=${2:-700}
cd "$(dirname "$0")/.." || exit 2
bad=0
for f in $(find src -name '*.[ch]' | sort); do
    n=$(wc -l < "$f")
    if [ "$n" -gt "$file_limit" ]; then
        printf '%5d  %s  (file over %d lines)\n' "$n" "$f" "$file_limit"
        bad=1
    fi
done
for f in $(find src -name '*.c' | sort); do
    out=$(awk -v f="$f" -v lim="$limit" '
        /^[a-zA-Z_].*\(/ && !/;[ \t]*$/ && !/^(typedef|struct|enum|static const|#)/ && !start { name = $0; start = NR; next }
        /^\}/ && start {
            n = NR - start + 1
            if (n > lim) {
                fn = name; sub(/\(.*/, "", fn); sub(/.*[ *]/, "", fn)
                printf "%s:%s\t%5d  %s:%d  %s\n", f, fn, n, f, start, name
            }
            start = 0
        }
    ' "$f")
    [ -n "$out" ] || continue
    while IFS='	' read -r key line; do
        case " $ALLOWED " in
        *" $key "*) echo "$line  (allowed, tools/long-functions.sh)" ;;
        *) echo "$line"; bad=1 ;;
        esac
    done <<EOF
$out
EOF
done
[ $bad = 0 ] && echo "size limits hold: no src/ file over $file_limit lines, no function over $limit lines outside ALLOWED"
exit $bad
