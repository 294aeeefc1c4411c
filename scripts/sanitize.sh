#!/usr/bin/env bash
# scripts/sanitize.sh [asan|tsan|all]  (default all)
#
# The test suite under the sanitizers, each in its own build folder (g++, RelWithDebInfo,
# no benchmarks, -march as in the normal build; configured and built incrementally):
#   asan  build-asan, -DSHAPE_SANITIZE=address,undefined: the whole ctest suite. The service
#         tests start the shape-server and shape-client binaries of the same build, so those
#         run sanitized too. A server's stderr goes to a log beside its database in a temp
#         folder that the test removes, so every report of every process goes to files in
#         build-asan/sanitizer-reports/ instead (log_path), printed below the summary. A
#         server that aborts on a finding also fails the test whose call it was serving.
#         UBSan reports are the exception: with g++ the UBSan runtime (libubsan) is a library
#         apart from ASan's and writes to stderr whatever log_path says, so they show in
#         the failed test's ctest output (counted below too). One from shape-server lands in
#         its temp log, which is removed with the folder: the test still fails (the server
#         aborts), and a re-run of that test alone shows the server's log if it prints it.
#         LeakSanitizer would ignore the third-party frames listed in scripts/lsan.supp,
#         if that file exists (none was needed so far: no leak was reported at all).
#   tsan  build-tsan, -DSHAPE_SANITIZE=thread: concurrency_test only (ingest, query, delete
#         and train at once on one Collection, in process: Debian's gRPC is not instrumented,
#         so the service tests would report inside it). OMP_NUM_THREADS=1: libgomp is not
#         instrumented, so TSan does not see its barriers and reports races between OpenMP
#         workers that cannot happen. The project's parallel loops therefore run on one thread
#         here (the threads of the test and of the Collection are what is checked). A
#         one-off run with clang-14, libomp and its TSan helper Archer (which does see
#         OpenMP's synchronisation) on 2 OpenMP threads found nothing in those loops either.
#         Its concurrent phase lasts 15 s per case instead of 3 (SHAPE_CONCURRENCY_SECONDS):
#         instrumented, a torus takes ~0.15 s to ingest instead of ~5 ms.
# Prints per mode the tests passed and failed, the sanitizer reports found and the time;
# exits 1 when a build or a test failed or any report was written.
# SHAPE_SANITIZE_JOBS (default 2) sets the build and ctest parallelism.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
mode=${1:-all}
case $mode in
  asan) modes=(asan) ;;
  tsan) modes=(tsan) ;;
  all) modes=(asan tsan) ;;
  *) echo "usage: scripts/sanitize.sh [asan|tsan|all]" >&2; exit 2 ;;
esac
jobs=${SHAPE_SANITIZE_JOBS:-2}

summary=()
failed=0
report_files=()

# One mode: configure, build, run the tests, collect the reports. Sets the summary line.
run_mode() {
  local name=$1 build sanitize targets=() tests=() start
  start=$(date +%s)
  case $name in
    asan) build=$root/build-asan sanitize=address,undefined ;;
    tsan) build=$root/build-tsan sanitize=thread targets=(--target concurrency_test)
          tests=(-R '^Index/Concurrency\.') ;;
  esac
  local reports=$build/sanitizer-reports
  local log=$build/sanitize-ctest.log

  echo "== $name: configure and build $build"
  mkdir -p "$build"
  if ! CC=gcc CXX=g++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DSHAPE_BUILD_BENCHMARKS=OFF -DSHAPE_SANITIZE=$sanitize >"$build/sanitize-configure.log" 2>&1; then
    cat "$build/sanitize-configure.log"
    summary+=("$(printf '%-5s configure failed (%s)' "$name" "$build/sanitize-configure.log")")
    failed=1
    return
  fi
  local build_start
  build_start=$(date +%s)
  # gtest_discover_tests runs each test binary at build time: leaks in third-party code
  # at its exit must be suppressed there too. (A missing suppressions file is an error.)
  local lsan=""
  [ -f "$root/scripts/lsan.supp" ] && lsan=suppressions=$root/scripts/lsan.supp
  if ! LSAN_OPTIONS=$lsan cmake --build "$build" -j"$jobs" "${targets[@]}"; then
    summary+=("$(printf '%-5s build failed' "$name")")
    failed=1
    return
  fi
  local build_seconds=$(($(date +%s) - build_start))

  rm -rf "$reports"
  mkdir -p "$reports"
  echo "== $name: tests (reports in $reports)"
  local test_start status
  test_start=$(date +%s)
  set +e
  if [ "$name" = asan ]; then
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=0:log_path=$reports/asan:log_exe_name=1 \
    LSAN_OPTIONS=$lsan \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:log_path=$reports/ubsan:log_exe_name=1 \
      ctest --test-dir "$build" --output-on-failure -j"$jobs" 2>&1 | tee "$log"
    status=${PIPESTATUS[0]}
  else
    local supp=""
    [ -f "$root/scripts/tsan.supp" ] && supp=:suppressions=$root/scripts/tsan.supp
    OMP_NUM_THREADS=1 SHAPE_CONCURRENCY_SECONDS=${SHAPE_CONCURRENCY_SECONDS:-15} \
    TSAN_OPTIONS=halt_on_error=0:exitcode=66:second_deadlock_stack=1:history_size=4:log_path=$reports/tsan:log_exe_name=1$supp \
      ctest --test-dir "$build" --output-on-failure -j"$jobs" "${tests[@]}" 2>&1 | tee "$log"
    status=${PIPESTATUS[0]}
  fi
  set -e
  local test_seconds=$(($(date +%s) - test_start))

  local counts passed total failed_tests
  counts=$(grep -Eo '[0-9]+ tests failed out of [0-9]+' "$log" | tail -n 1)
  failed_tests=$(awk '{print $1}' <<<"${counts:-0 x x x x 0}")
  total=$(awk '{print $NF}' <<<"${counts:-0 x x x x 0}")
  passed=$((total - failed_tests))
  [ "$total" -gt 0 ] || status=1

  local files=() found=0 f on_stderr
  mapfile -t files < <(find "$reports" -type f | sort)
  for f in "${files[@]}"; do
    report_files+=("$f")
    found=$((found + 1))
  done
  # Reports written to a test's stderr (UBSan's, see above) are in the ctest output.
  on_stderr=$(grep -cE 'runtime error: |ERROR: (AddressSanitizer|LeakSanitizer)|WARNING: ThreadSanitizer' \
    "$log" || true)
  if [ "$on_stderr" -gt 0 ]; then
    found=$((found + on_stderr))
    report_files+=("$log (the lines above, in the ctest output)")
  fi
  [ "$status" -eq 0 ] && [ "$found" -eq 0 ] || failed=1
  summary+=("$(printf '%-5s %4d passed %3d failed of %4d tests   %3d sanitizer reports   build %4ds  tests %4ds  total %4ds' \
    "$name" "$passed" "$failed_tests" "$total" "$found" "$build_seconds" "$test_seconds" \
    "$(($(date +%s) - start))")")
}

for m in "${modes[@]}"; do run_mode "$m"; done

if [ ${#report_files[@]} -gt 0 ]; then
  echo
  echo "== sanitizer reports"
  for f in "${report_files[@]}"; do
    echo "---- $f"
    if [ -f "$f" ]; then head -n 120 "$f"; else
      grep -nE -A 12 'runtime error: |ERROR: (AddressSanitizer|LeakSanitizer)|WARNING: ThreadSanitizer' \
        "${f%% *}" | head -n 200
    fi
  done
fi
echo
echo "== summary"
printf '%s\n' "${summary[@]}"
exit "$failed"
