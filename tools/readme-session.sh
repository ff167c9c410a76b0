#!/bin/sh
# tools/readme-session.sh [BUILD] — runs README.md's "A session" exactly as written: extracts
# the first ```sh block after the "## A session" heading, and runs it with `sh -eu` in an empty
# folder (BUILD/readme-session/work) with BUILD on PATH (as `make install` would put `pandas`
# there).  A sibling folder `shared` links to the repository's ../shared when it exists, so the
# lines that name ../shared/data run; without it those lines (each logical line, continuations
# joined) are skipped and reported.  Exit status: the session's.  `make test-readme`; CI runs it.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build}" && pwd)
DIR="$BUILD/readme-session"
rm -rf "$DIR"
mkdir -p "$DIR/work"
if [ -d "$ROOT/../shared/data" ]; then ln -s "$(cd "$ROOT/../shared" && pwd)" "$DIR/shared"; fi
# the block, continuation lines joined so that a skipped command is skipped whole
awk '/^## A session/ {s = 1; next}
     s == 1 && /^```sh/ {s = 2; next}
     s == 2 && /^```/ {exit}
     s == 2 {print}' "$ROOT/README.md" |
awk '{ if (sub(/\\$/, "")) { acc = acc $0; next } print acc $0; acc = "" }' > "$DIR/session.sh"
[ -s "$DIR/session.sh" ] || { echo "readme-session: no sh block under '## A session'"; exit 1; }
if [ ! -e "$DIR/shared" ]; then
    grep -n '\.\./shared' "$DIR/session.sh" | sed 's/^/readme-session: skipped (no ..\/shared): /' || true
    grep -v '\.\./shared' "$DIR/session.sh" > "$DIR/session.run"
else
    cp "$DIR/session.sh" "$DIR/session.run"
fi
echo "readme-session: running $(grep -c . "$DIR/session.run") lines of README.md in $DIR/work"
cd "$DIR/work"
PATH="$BUILD:$PATH" PANDAS_CACHE="$DIR/cache" sh -eux "$DIR/session.run"
echo "readme-session: the README's session ran as written"
