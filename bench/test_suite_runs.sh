#!/usr/bin/env bash
# The README's test command, as CI runs it: in a fresh clone of this checkout's HEAD with
# ../shared beside it, RUNS times in a row; with --load, while a niced build of the
# project in a second clone keeps the machine busy (make -j2, rebuilt from scratch in a
# loop). Prints one line per run (seconds, exit code, ctest's summary lines) and keeps
# each run's log.
#
#   bench/test_suite_runs.sh [--load] [RUNS] [LOGDIR]     (defaults: 1, /tmp/selmlt-suite-runs)
set -uo pipefail
cd "$(dirname "$0")/.."
load=0
if [ "${1:-}" = "--load" ]; then load=1; shift; fi
runs="${1:-1}"
logs="${2:-/tmp/selmlt-suite-runs}"
mkdir -p "$logs"
shared="$(cd ../shared && pwd)"
cmd="$(grep -m1 -A2 '^Install, build and run the tests' README.md | grep -m1 '^    bash ' | sed 's/^    //')"
if [ -z "$cmd" ]; then echo "error: README.md: no test command found" >&2; exit 2; fi
echo "test command: $cmd"
loader=""
if [ "$load" = 1 ]; then
  ld=$(mktemp -d)
  git clone -q . "$ld/x"
  ln -s "$shared" "$ld/shared"
  # Its own session, so that the whole loop (make and the compilers) is killed at the end.
  setsid bash -c "cd '$ld/x' && cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DSELMLT_FUZZ=OFF >/dev/null &&
    while true; do nice -n 10 cmake --build build -j2 >/dev/null 2>&1; rm -rf build/CMakeFiles/selmlt_core.dir; done" &
  loader=$!
  echo "load: a niced build loop in $ld (pid $loader)"
fi
for i in $(seq 1 "$runs"); do
  # As on a clean CI machine: no test renders cached by an earlier run (checked_render.cpp).
  rm -rf "${TMPDIR:-/tmp}/selmlt-test-runs-$(id -u)"
  d=$(mktemp -d)
  git clone -q . "$d/x"
  ln -s "$shared" "$d/shared"
  t0=$(date +%s)
  ( cd "$d/x" && CI=true bash -c "$cmd" ) >"$logs/run-$i.log" 2>&1
  rc=$?
  t1=$(date +%s)
  summary=$(grep -E "tests passed|tests failed|Total Test time" "$logs/run-$i.log" | tr '\n' ' ')
  echo "run $i: $((t1 - t0)) s, exit $rc, $summary(log: $logs/run-$i.log)"
  rm -rf "$d"
done
if [ -n "$loader" ]; then kill -- -"$loader" 2>/dev/null; sleep 1; rm -rf "$ld"; fi
