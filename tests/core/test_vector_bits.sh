#!/bin/sh
# The integrator's loops in both versions (core/dt_vector.h: AVX2 where the CPU has it, the
# baseline SSE2 build) give a run the same bits: test_record_bits against dtcore and against
# dtcore_novec print the same hashes, for output.anti_alias 1 (the measurement chain's loops
# cloned too) and 0. (On a CPU without AVX2 both run the baseline.)
#   test_vector_bits.sh RECORD_BITS RECORD_BITS_NOVEC
set -eu
for aa in 1 0; do
  a=$("$1" $aa) || { echo "FAIL: $1 $aa: $a"; exit 1; }
  b=$("$2" $aa) || { echo "FAIL: $2 $aa: $b"; exit 1; }
  echo "anti_alias $aa:"
  echo "$a"
  if [ "$a" != "$b" ]; then
    echo "FAIL: the baseline build differs (anti_alias $aa):"
    echo "$b"
    exit 1
  fi
done
grep -q avx2 /proc/cpuinfo && echo "ok: AVX2 clones and baseline agree bit for bit" ||
  echo "ok (this CPU has no AVX2: both ran the baseline)"
