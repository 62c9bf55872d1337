#!/bin/sh
# The README's parameter table is the output of `drivetrain params` (one source: core/params.c).
set -eu
bin=$1 readme=$2
"$bin" params > "${TMPDIR:-/tmp}/dt_params.$$"
status=0
while IFS= read -r line; do
  grep -qxF -- "$line" "$readme" || { echo "README lacks: $line"; status=1; }
done < "${TMPDIR:-/tmp}/dt_params.$$"
rm -f "${TMPDIR:-/tmp}/dt_params.$$"
[ $status = 0 ] && echo "readme_params: 1 passed, 0 failed" || echo "readme_params: 0 passed, 1 failed"
exit $status
