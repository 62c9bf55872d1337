#!/bin/sh
# The test command: installs what is missing, builds with warnings as errors and runs every
# test (ctest), then builds again with AddressSanitizer + UndefinedBehaviorSanitizer for the
# core, api and render tests, and with ThreadSanitizer for the server tests.
set -eu
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
JOBS=$(nproc)
export CTEST_OUTPUT_ON_FAILURE=1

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
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1" \
    ctest --test-dir build/tsan --timeout 1800 -L server
fi
echo "== all tests passed"
