#!/usr/bin/env bash
# The host code under AddressSanitizer and UndefinedBehaviorSanitizer (a second build with
# SELMLT_SANITIZE=ON), running the unit tests that exercise host code: scene loading and
# bad input, images, the mask, the program cache, the BVH builder on its edge cases (a
# single leaf, a deep soup), MMLT's host side (its wavefront driver on the quickest of the
# wavefront tests; the rest through the CLI), the CLI end to end (those tests run the
# sanitized selmlt: every method, the selective layers, bad options), device faults and
# interruptions, the device teams. Left out, because under the sanitizers they would only
# repeat the Release run: tests whose host side is a scene load and a kernel probe that
# the tests above already cover (BSDF probes, traversal against Embree and brute force,
# every kernel variant's build, the struct layouts, the sample-source replay, the MMLT
# chain replay, the MIS probe), the fault sweeps (hundreds of renders through host code
# the other tests run too), the scene scripts, and the fuzz run (it has its own sanitized
# build). The kernels run on the OpenCL device as ever; only host code is instrumented.
#
#   scripts/sanitized-tests.sh            (SANITIZE_BUILD: the build folder, default build-sanitize)
#
# Also left out: Cli.PoclRunsTheGenericWorkGroupFunctionsBuiltWithTheProgram, a check of
# PoCL's kernel cache whose renders start from an empty one, so PoCL's LLVM compiles in the
# process, and LeakSanitizer reports LLVM's allocations at exit (none of them ours).
# And renders whose host side the selection covers (MMLT's small step and
# bootstrap size are settings other Cli tests pass through; the two-device merge runs in
# the smaller ScaleOut tests; the two-device test alone took 250 s sanitized, loaded).
#
# A sanitizer report (LeakSanitizer's included: PoCL 3.1 reports no leak) ends the
# process with exit code 86, so that a test expecting an error exit (1 or 2) fails on it
# too. Checked by planting a heap over-read in `selmlt info`: Cli.HelpDevicesInfoCompare
# failed with AddressSanitizer's report.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${SANITIZE_BUILD:-build-sanitize}"
# The tests/unit files none of whose tests the selection below runs are not built (a test
# added to the selection from one of them must take its file off this list).
LEFT_OUT="test_bsdf;test_layout;test_mis;test_mmlt_chains;test_omc_choice;test_sample_source;test_skip_work;test_sobol_points"
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Debug -DSELMLT_SANITIZE=ON -DSELMLT_BUILD_BENCH=OFF -DSELMLT_FUZZ=OFF \
  "-DSELMLT_UNIT_TESTS_LEFT_OUT=$LEFT_OUT" >/dev/null
cmake --build "$BUILD" -j2 --target unit_tests
# intercept_tls_get_addr=0: with it on, LeakSanitizer's own tracer crashed at exit in a third
# of the runs of Faults.KernelThatFailsToBuild... ("Tracer caught signal 11 ... LeakSanitizer
# has encountered a fatal error", exit 86: a known runtime bug with dynamic TLS, which
# PoCL's LLVM uses, google/sanitizers#1267); off, 8 of 8 passed. Off, dynamic TLS blocks
# are no roots of the leak scan: that could report a false leak, never hide one.
export ASAN_OPTIONS="exitcode=86:detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:intercept_tls_get_addr=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=86"
ctest --test-dir "$BUILD" -L unit -j2 --output-on-failure --no-tests=error \
  -R '^(SceneLoader|LoaderGeometry|Cli|Issue6/BadSceneCli|BadSceneCli|Faults|BoundedLaunches|Image|Mask|KernelBuildCache|TraversalEdgeCases\.SingleLeafAndRandomSoup|ScaleStreams|ScaleBalance|ScaleTeam|ScaleOut\.|Wavefront\.MisAndSelective)' \
  -E '^(Faults\.Every|Cli\.MmltSmallStepSetsTheStepSize|Cli\.MmltBootstrapFitsTheRender|ScaleOut\.TwoDevicesAgreeWithOneForEveryMethod|Cli\.PoclRunsTheGenericWorkGroupFunctionsBuiltWithTheProgram)'
