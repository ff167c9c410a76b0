#!/bin/sh
# tools/kill-test.sh [TRIALS] [BUILD] — kill -9 of `pandas train` at random moments, then
# `--resume`: the resumed run must always continue, finish, and (one thread) log exactly the
# step losses of an uninterrupted run (bit for bit: the JSONL log prints %.17g).
#
#   tools/kill-test.sh            20 trials with build/pandas (make first)
#   tools/kill-test.sh 50 build/asan
#
# Each trial starts a fresh training, kills it with SIGKILL after a random delay within the
# uninterrupted run's wall time (odd trials: from the start, so also before the first
# checkpoint; even trials: from the moment the first state file appears, so during steps and
# checkpoint writes), then resumes (again and again if needed: a kill before the first state leaves
# nothing to resume, so that trial restarts without --resume) until the run exits 0; the lock
# file the killed process left must not block the resume.  The last logged loss of each step is
# compared with the reference run's.  Not part of `make test` (about a minute); see
# docs/reliability.md.  Exit status 1 when any trial differs or fails.
set -u
TRIALS=${1:-20}
BUILD=${2:-build}
P="$(cd "$BUILD" && pwd)/pandas"
[ -x "$P" ] || { echo "kill-test: $P not built (run make)" >&2; exit 2; }
W=$(mktemp -d "${TMPDIR:-/tmp}/pandas-kill-test.XXXXXX")
trap 'rm -rf "$W"' EXIT
export PANDAS_QUIET=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
STEPS=60
OPTS="--cache $W/cache --steps $STEPS --checkpoint-steps 3 --width 8 --blocks 1 --k-eig 8 \
--latent 4 --decoder-width 8 --decoder-layers 1 --dropout 0.2 --threads 1 --val-every 0 \
--train s01 --seed 5"

"$P" synth hand --out "$W/set" --identities 1 --poses 6 --sequences 0 --remeshed 0 \
    --vertices 300 --quiet >/dev/null || { echo "kill-test: synth failed" >&2; exit 1; }

# losses LOG: "step loss" lines, the last logged loss of every step, sorted by step
losses() {
    sed -n 's/^{"step": \([0-9]*\), "epoch": [0-9]*, "subject": "[^"]*", "loss": \([^,]*\),.*}$/\1 \2/p' "$1" |
        awk '{ l[$1] = $2 } END { for (s in l) print s, l[s] }' | sort -n
}

t0=$(date +%s.%N)
"$P" train --data "$W/set" --out "$W/ref.safetensors" $OPTS >"$W/ref.out" 2>&1 ||
    { echo "kill-test: the reference run failed:"; cat "$W/ref.out"; exit 1; }
t1=$(date +%s.%N)
losses "$W/ref.safetensors.log.jsonl" >"$W/ref.losses"
[ "$(wc -l <"$W/ref.losses")" -eq "$STEPS" ] || { echo "kill-test: reference log incomplete"; exit 1; }
# the uninterrupted run's wall time in ms (the operators are cached now, as for every trial)
span=$(echo "$t0 $t1" | awk '{ printf "%d", ($2 - $1) * 1000 }')
[ "$span" -ge 50 ] || span=50

bad=0 kills=0 early=0
i=1
while [ "$i" -le "$TRIALS" ]; do
    d="$W/t$i"
    mkdir -p "$d"
    out="$d/m.safetensors"
    delay=$(awk -v s="$span" -v r="$(od -An -N4 -tu4 /dev/urandom)" \
        'BEGIN { printf "%.3f", (r % (s + 1)) / 1000 }')
    "$P" train --data "$W/set" --out "$out" $OPTS >"$d/run.out" 2>&1 &
    pid=$!
    if [ $((i % 2)) = 0 ]; then
        # even trials: from the first checkpoint on, so that most kills hit training steps and
        # checkpoint writes rather than the start-up
        n=0
        while [ ! -f "$out.state" ] && [ "$n" -lt 500 ] && kill -0 "$pid" 2>/dev/null; do
            sleep 0.01
            n=$((n + 1))
        done
        delay=$(echo "$delay" | awk '{ printf "%.3f", $1 / 2 }')
        when="${delay}s after the first state"
    else
        when="${delay}s after the start"
    fi
    sleep "$delay"
    if kill -9 "$pid" 2>/dev/null; then kills=$((kills + 1)); fi
    wait "$pid" 2>/dev/null
    tries=0
    while :; do
        tries=$((tries + 1))
        if [ -f "$out.state" ]; then
            "$P" train --data "$W/set" --out "$out" $OPTS --resume >"$d/resume.out" 2>&1 && break
        else
            early=$((early + 1))   # killed before the first state: start again
            "$P" train --data "$W/set" --out "$out" $OPTS >"$d/resume.out" 2>&1 && break
        fi
        if [ "$tries" -ge 3 ]; then
            echo "trial $i: resume failed 3 times (killed $when):"
            cat "$d/resume.out"
            bad=$((bad + 1))
            break
        fi
    done
    losses "$out.log.jsonl" >"$d/losses"
    if cmp -s "$W/ref.losses" "$d/losses"; then
        echo "trial $i: killed $when, resumed: $STEPS step losses identical"
    else
        echo "trial $i: killed $when: the losses differ from the uninterrupted run:"
        diff "$W/ref.losses" "$d/losses" | head -n 6
        bad=$((bad + 1))
    fi
    [ -e "$out.lock" ] && { echo "trial $i: $out.lock left after the run"; bad=$((bad + 1)); }
    i=$((i + 1))
done
echo "kill-test: $TRIALS trials, $kills killed while running ($early before the first state)," \
    "$bad failed"
[ "$bad" -eq 0 ]
