#!/bin/sh
# output.anti_alias 0 gives today's bytes: the hashes test_record_bits prints for it (records
# and TSA of every scenario, noisy, at 777 rpm, with discard 0) equal record_bits_aa0.txt,
# taken from main at commit 2e5dc8b, the code before the measurement chain (DIAGNOSTICS.md 8).
#   test_golden_bits.sh RECORD_BITS GOLDEN
set -eu
got=$("$1" 0) || { echo "FAIL: $1 0: $got"; exit 1; }
if [ "$got" != "$(cat "$2")" ]; then
  echo "FAIL: anti_alias 0 differs from 2e5dc8b's bytes:"
  printf '%s\n' "$got" | diff "$2" - || true
  exit 1
fi
echo "$got"
echo "ok: anti_alias 0 gives the bytes of 2e5dc8b"
