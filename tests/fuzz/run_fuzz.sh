#!/usr/bin/env bash
# Short libFuzzer run of every fuzz target, as CI does it:
#   bash tests/fuzz/run_fuzz.sh [BUILD_DIR] [SECONDS_PER_TARGET]
# Configures BUILD_DIR (default build-fuzz) with clang, ASan + UBSan and ROTORBENCH_FUZZ, builds
# the fuzz_* targets, and runs each for SECONDS (default 20) from its seed corpus (seeds/<name>,
# copied so that the committed seeds stay as they are). A crash, leak, sanitizer report, escaped
# exception or timeout fails the run and names the input; copy it to regressions/<name>/ with a
# name that says what it was, fix the bug, and FuzzReplay.<name> keeps it fixed in every build.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="${1:-$root/build-fuzz}"
secs="${2:-20}"
# A fixed seed (FUZZ_SEED, default 1) makes CI's run the same sequence of inputs every time, so a
# red fuzz stage is reproducible; FUZZ_SEED=0 lets libFuzzer pick one (longer campaigns).
seed="${FUZZ_SEED:-1}"
mkdir -p "$build"
CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DROTORBENCH_FUZZ=ON -DROTORBENCH_SANITIZE=ON -DROTORBENCH_BUILD_GUI=OFF -DROTORBENCH_BUILD_BENCHMARKS=OFF -DROTORBENCH_BUILD_PYTHON=OFF \
  > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
cmake --build "$build" -j"$(nproc)" --target fuzz_all > "$build/fuzz_build.log" 2>&1 || { tail -40 "$build/fuzz_build.log"; exit 1; }
status=0
for exe in "$build"/tests/fuzz/fuzz_*; do
  name="${exe##*/fuzz_}"
  work="$build/fuzz_corpus/$name"
  mkdir -p "$work" "$build/fuzz_artifacts/$name"
  [ -d "$here/seeds/$name" ] && cp -n "$here/seeds/$name"/* "$work"/ 2>/dev/null || true
  # -max_len bounds the inputs the fuzzer makes (the seeds are a few KiB); -rss_limit_mb and
  # -timeout turn runaway memory and hangs into failures.
  if "$exe" -seed="$seed" -max_total_time="$secs" -max_len=16384 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$build/fuzz_artifacts/$name/" "$work" > "$build/fuzz_$name.log" 2>&1; then
    echo "fuzz $name: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$build/fuzz_$name.log" | grep -o '[0-9]*$') runs in ${secs} s, no failure"
  else
    status=1
    echo "fuzz $name: FAILED, input kept in $build/fuzz_artifacts/$name/:"
    grep -E "ERROR|SUMMARY|Test unit written|terminate|what\(\)" "$build/fuzz_$name.log" | head -8
  fi
done
exit $status
