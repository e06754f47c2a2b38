#!/usr/bin/env bash
# The fuzz target's short run for the test suite (Fuzz.SceneLoaderShortRun): a fresh
# corpus seeded with the small shared and project scenes and the regression inputs,
# 20000 executions with a fixed seed. Fails on any crash, sanitizer report or broken
# invariant (libFuzzer exits non-zero and writes the input under WORK/artifacts/).
#   short_run.sh FUZZ_BINARY SHARED_DIR WORK_DIR [RUNS]
set -euo pipefail
BIN="$1" SHARED="$2" WORK="$3" RUNS="${4:-20000}"
SRC="$(cd "$(dirname "$0")/../.." && pwd)"
rm -rf "$WORK"
mkdir -p "$WORK/corpus" "$WORK/artifacts"
python3 "$SRC/tests/fuzz/make_seeds.py" "$WORK/seeds" "$SHARED/scenes" "$SRC/scenes" \
  --max-bytes 8192 2>/dev/null
cp "$SRC"/tests/fuzz/regressions/*.gl* "$WORK/seeds/"
cd "$WORK"
"$BIN" -runs="$RUNS" -seed=1 -max_len=8192 -rss_limit_mb=2048 -timeout=30 \
  -artifact_prefix="$WORK/artifacts/" -print_final_stats=1 corpus seeds 2>&1 | tail -n 25
