#!/bin/sh
# The test command: installs what is missing, checks the C sources' format (.clang-format),
# builds with warnings as errors and runs every
# test (ctest), then builds again with AddressSanitizer + UndefinedBehaviorSanitizer for the
# core, api and render tests, and with ThreadSanitizer for the server tests; then fuzzes the
# job-request parser for 60 s (tests/fuzz/run.sh) and runs the container test (docker/test.sh:
# it installs docker.io and starts dockerd where they are missing, and makes its Debian base
# locally; its status 77, only where no Docker engine can be started, is reported with the
# reason and is not a failure).
set -eu
cd "$(dirname "$0")/.."
WITH_BROWSER=1 ./scripts/install-deps.sh
JOBS=$(nproc)
export CTEST_OUTPUT_ON_FAILURE=1

echo "== format: the C sources as .clang-format says"
./scripts/check-format.sh

echo "== build (RelWithDebInfo, -Werror) and all tests"
cmake -S . -B build/test -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDT_WERROR=ON >/dev/null
cmake --build build/test -j "$JOBS"
ctest --test-dir build/test -j "$JOBS" --timeout 900

echo "== AddressSanitizer + UndefinedBehaviorSanitizer: core, api, render"
cmake -S . -B build/asan -DCMAKE_BUILD_TYPE=Debug -DDT_SANITIZE=address,undefined \
      -DCMAKE_C_FLAGS=-O1 >/dev/null
cmake --build build/asan -j "$JOBS"
LSAN_OPTIONS="suppressions=$(pwd)/tests/lsan.supp" \
  ctest --test-dir build/asan -j "$JOBS" --timeout 1800 -L 'core|api|render'

if ctest --test-dir build/test -N -L server | grep -q 'Total Tests: [1-9]'; then
  echo "== ThreadSanitizer: server"
  cmake -S . -B build/tsan -DCMAKE_BUILD_TYPE=Debug -DDT_SANITIZE=thread \
        -DCMAKE_C_FLAGS=-O1 >/dev/null
  cmake --build build/tsan -j "$JOBS"
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(pwd)/tests/tsan.supp" \
    ctest --test-dir build/tsan --timeout 1800 -L server
fi

echo "== libFuzzer (clang, ASan + UBSan): the job-request parser, 60 s"
./tests/fuzz/run.sh

echo "== container: docker/test.sh"
rc=0
./docker/test.sh || rc=$?
if [ "$rc" = 77 ]; then
  echo "   not run (status 77, reason above): the API suite ran against the native server instead"
elif [ "$rc" != 0 ]; then
  exit "$rc"
fi
echo "== all tests passed"
