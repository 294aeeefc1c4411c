#!/usr/bin/env bash
# scripts/fuzz.sh [SECONDS_PER_TARGET]  (default 60)
#
# Builds the libFuzzer targets in build-fuzz (clang-14, ASan + UBSan; configured on first
# use), then runs every fuzz_* executable there for SECONDS, one after the other (the machine
# is shared: one fuzzing job at a time). Before a run, the target's seed generator
# (seed_fuzz_<name>) writes its corpus and the small committed inputs of
# tests/fuzz_regressions/<name>/ are added. Corpora grow in fuzz-corpus/<target>, findings
# (crash-, leak-, timeout-, oom- files) land in fuzz-artifacts/<target>; both are git-ignored.
# Prints per target the executions, executions per second and new findings, then a total.
# Exit status 1 when anything was found (or a target failed to run).
#
# Reproduce a finding:  build-fuzz/fuzz/<target> fuzz-artifacts/<target>/crash-...
# Once it is fixed, copy the file into tests/fuzz_regressions/<name>/ (ctest replays it).
# SHAPE_FUZZ_BUILD (build folder) and SHAPE_FUZZ_ARGS (extra libFuzzer flags) override.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
seconds=${1:-60}
case $seconds in '' | *[!0-9]*) echo "usage: scripts/fuzz.sh [SECONDS_PER_TARGET]" >&2; exit 2 ;; esac
build=${SHAPE_FUZZ_BUILD:-$root/build-fuzz}
read -r -a extra <<<"${SHAPE_FUZZ_ARGS:-}"

if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -DSHAPE_BUILD_FUZZERS=ON \
    -DSHAPE_BUILD_TESTS=OFF -DSHAPE_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DSHAPE_ARCH=
fi
cmake --build "$build" --target fuzzers -j2

mapfile -t targets < <(find "$build/fuzz" -maxdepth 1 -type f -perm -u+x -name 'fuzz_*' \
  -printf '%f\n' | sort)
if [ ${#targets[@]} -eq 0 ]; then
  echo "fuzz.sh: no fuzz_* executables in $build/fuzz" >&2
  exit 1
fi

findings() { find "$1" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'leak-*' \
  -o -name 'timeout-*' -o -name 'oom-*' \) -printf '%f\n' | sort; }

total_runs=0 total_found=0 failed=0
report=()
for target in "${targets[@]}"; do
  name=${target#fuzz_}
  corpus=$root/fuzz-corpus/$target
  artifacts=$root/fuzz-artifacts/$target
  mkdir -p "$corpus" "$artifacts"
  if [ -x "$build/fuzz/seed_$target" ]; then "$build/fuzz/seed_$target" "$corpus"; fi
  # Committed inputs up to 4 KiB join the corpus; a larger one (ctest replays it) would make
  # libFuzzer mutate inputs of that size from the start, several times slower.
  if [ -d "$root/tests/fuzz_regressions/$name" ]; then
    find "$root/tests/fuzz_regressions/$name" -maxdepth 1 -type f -size -4097c \
      -exec cp {} "$corpus/" \;
  fi
  dict=()
  if [ -f "$root/fuzz/$target.dict" ]; then dict=(-dict="$root/fuzz/$target.dict"); fi
  before=$(findings "$artifacts")
  log=$artifacts/last-run.log
  echo "== $target: ${seconds}s, corpus $corpus (log $log)"
  set +e
  "$build/fuzz/$target" "${dict[@]}" -max_total_time="$seconds" -rss_limit_mb=2048 \
    -max_len=65536 -timeout=30 -print_final_stats=1 -artifact_prefix="$artifacts/" \
    "${extra[@]}" "$corpus" >"$log" 2>&1
  status=$?
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
  new=$(comm -13 <(echo "$before") <(findings "$artifacts") | sed '/^$/d')
  found=$(printf '%s' "$new" | grep -c . || true)
  line="$(printf '%-28s %12s executions %8s exec/s %3d new findings' "$target" "${runs:-?}" \
    "${rate:-?}" "$found")"
  if [ "$status" -ne 0 ] && [ "$found" -eq 0 ]; then
    line="$line  (exit status $status: see $log)"
    failed=1
  fi
  report+=("$line")
  while read -r f; do [ -n "$f" ] && report+=("    $artifacts/$f"); done <<<"$new"
  total_runs=$((total_runs + ${runs:-0}))
  total_found=$((total_found + found))
done

echo
printf '%s\n' "${report[@]}"
printf '%-28s %12s executions %19s %3d new findings\n' "total" "$total_runs" "" "$total_found"
[ "$total_found" -eq 0 ] && [ "$failed" -eq 0 ]
