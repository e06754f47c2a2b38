#!/usr/bin/env bash
# Builds the libFuzzer target on the scene loader (tests/fuzz, clang with ASan and UBSan)
# and runs it for a given number of executions, seeded with the shared scenes and the
# project's own (made self-contained by tests/fuzz/make_seeds.py).
#
#   bench/fuzz.sh [RUNS] [more libFuzzer options]     (default RUNS: 10000000)
#
# Environment: FUZZ_BUILD (default build-fuzz), FUZZ_CXX (default clang++),
# SELMLT_SHARED_DIR (default ../shared). The corpus grows in $FUZZ_BUILD/corpus (kept
# between runs); a crash is written to $FUZZ_BUILD/artifacts/ and the script exits
# non-zero. A crash found becomes a regression input in tests/fuzz/regressions/.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-10000000}"
shift || true
BUILD="${FUZZ_BUILD:-build-fuzz}"
CXX_FUZZ="${FUZZ_CXX:-clang++}"
SHARED="${SELMLT_SHARED_DIR:-../shared}"
command -v "$CXX_FUZZ" >/dev/null || { echo "fuzz.sh: $CXX_FUZZ not found (apt-get install clang)" >&2; exit 2; }

cmake -S tests/fuzz -B "$BUILD" -DCMAKE_CXX_COMPILER="$CXX_FUZZ" >/dev/null
cmake --build "$BUILD" -j2 >/dev/null
python3 tests/fuzz/make_seeds.py "$BUILD/seeds" "$SHARED/scenes" scenes --max-bytes 65536 2>/dev/null
cp tests/fuzz/regressions/* "$BUILD/seeds/" 2>/dev/null || true
mkdir -p "$BUILD/corpus" "$BUILD/artifacts"
echo "fuzz.sh: $RUNS executions, started $(date -u +%FT%TZ)"
start=$(date +%s)
"$BUILD/fuzz_scene_loader" -runs="$RUNS" -max_len=16384 -rss_limit_mb=2048 -timeout=30 \
  -print_final_stats=1 -artifact_prefix="$BUILD/artifacts/" "$@" "$BUILD/corpus" "$BUILD/seeds"
echo "fuzz.sh: $RUNS executions without a crash in $(( $(date +%s) - start )) s"
