#!/bin/sh
# Bounded libFuzzer run of the job-request parser (fuzz_request), for the test command.
# Builds build/fuzz with clang (-DDT_FUZZ=ON: fuzzer coverage + ASan + UBSan), then fuzzes for
# FUZZ_SECONDS (60) from the seed corpus and the past findings. New corpus entries go to a
# temporary folder, never into the repository; so do crash artifacts, which are kept (with
# the path printed) when the run fails. A finding is fixed, then its input copied into
# tests/fuzz/regressions/, which fuzz_replay (ctest fuzz_regressions) replays in every build.
set -eu
cd "$(dirname "$0")/../.."
secs=${FUZZ_SECONDS:-60}
CC=clang cmake -S . -B build/fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDT_FUZZ=ON >/dev/null
cmake --build build/fuzz -j "$(nproc)" --target fuzz_request >/dev/null
work=$(mktemp -d /tmp/dt-fuzz-XXXXXX)
mkdir "$work/corpus"
rc=0
build/fuzz/tests/fuzz/fuzz_request -max_total_time="$secs" -timeout=5 -rss_limit_mb=2048 \
  -max_len=4096 -dict=tests/fuzz/request.dict -artifact_prefix="$work/" \
  -print_final_stats=1 "$work/corpus" tests/fuzz/corpus tests/fuzz/regressions \
  >"$work/fuzz.log" 2>&1 || rc=$?
grep -E '^(stat::|#[0-9]+ *DONE|Done )' "$work/fuzz.log" || true
if [ "$rc" -ne 0 ]; then
  tail -n 40 "$work/fuzz.log"
  echo "fuzz_request: FAILED (status $rc); log and inputs kept in $work" >&2
  ls "$work" | grep -E '^(crash|leak|timeout|oom|slow-unit)-' | sed "s|^|  $work/|" >&2 || true
  exit 1
fi
echo "fuzz_request: ${secs} s, no finding ($(ls "$work/corpus" | wc -l) new corpus entries, discarded)"
rm -rf "$work"
