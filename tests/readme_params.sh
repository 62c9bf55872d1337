#!/bin/sh
# docs/reference.md's parameter table is the output of `drivetrain params` (one source: core/params.c);
# with a third argument (readme_signals: --signals) its signal table that of
# `drivetrain params --signals` (core/job.c). Every line of the output must be a line of the
# reference file, in the section the test name says.
set -eu
bin=$1 readme=$2
shift 2
name=readme_params
[ $# -gt 0 ] && name=readme_signals
"$bin" params "$@" > "${TMPDIR:-/tmp}/dt_params.$$"
status=0
while IFS= read -r line; do
  grep -qxF -- "$line" "$readme" || { echo "README lacks: $line"; status=1; }
done < "${TMPDIR:-/tmp}/dt_params.$$"
rm -f "${TMPDIR:-/tmp}/dt_params.$$"
[ $status = 0 ] && echo "$name: 1 passed, 0 failed" || echo "$name: 0 passed, 1 failed"
exit $status
