#!/bin/sh
# The integrator's loops in both versions (core/dt_vector.h: AVX2 where the CPU has it, the
# baseline SSE2 build) give a run the same bits: test_record_bits against dtcore and against
# dtcore_novec print the same hashes. (On a CPU without AVX2 both run the baseline.)
#   test_vector_bits.sh RECORD_BITS RECORD_BITS_NOVEC
set -eu
a=$("$1") || { echo "FAIL: $1: $a"; exit 1; }
b=$("$2") || { echo "FAIL: $2: $b"; exit 1; }
echo "$a"
if [ "$a" != "$b" ]; then
  echo "FAIL: the baseline build differs:"
  echo "$b"
  exit 1
fi
grep -q avx2 /proc/cpuinfo && echo "ok: AVX2 clones and baseline agree bit for bit" ||
  echo "ok (this CPU has no AVX2: both ran the baseline)"
