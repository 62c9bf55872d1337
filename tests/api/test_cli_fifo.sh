#!/bin/sh
# test_cli_fifo: diagnose and plot read only regular files from a run folder (issue 20: a FIFO
# as tsa/pinion.csv made diagnose wait for a writer for ever). Each file they read (job.json,
# tsa/pinion.csv, tsa/wheel.csv, signals/NAME.csv, spectra/NAME.json), in the run or in the
# --compare baseline, replaced by a FIFO (and once by a link to /dev/null, a character
# device): exit 2 and the path named with what it is, at once. Every command runs under
# `timeout 60`, so a regression fails (status 124) rather than hangs; no writer ever opens
# the FIFOs. The untouched folders still diagnose and plot (exit 0).
# usage: test_cli_fifo.sh DRIVETRAIN
set -u
DT=$1
W=$(mktemp -d "${TMPDIR:-/tmp}/test_cli_fifo.XXXXXX")
trap 'rm -rf "$W"' EXIT
fails=0
checks=0
ok() { checks=$((checks + 1)); }
bad() { checks=$((checks + 1)); fails=$((fails + 1)); echo "test_cli_fifo: FAIL: $*" >&2; }
expect() { if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi; }
has() { if grep -qF -- "$3" "$2"; then ok; else bad "$1: '$3' not in: $(head -c 400 "$2")"; fi; }

echo '{"output":{"duration":1.0}}' > "$W/h.json"
echo '{"scenario":"local","output":{"duration":1.0}}' > "$W/l.json"
"$DT" run "$W/h.json" --out "$W/h" --quiet --signals dte,y2_ddot; expect "run healthy" $? 0
"$DT" run "$W/l.json" --out "$W/l" --quiet --signals dte,y2_ddot; expect "run local" $? 0

# cmd WHAT WANT-STATUS COMMAND...: the status, under a hang guard
cmd() {
  _what=$1 _want=$2; shift 2
  timeout 60 "$@" > "$W/out" 2> "$W/err"
  _rc=$?
  [ "$_rc" != 124 ] || { bad "$_what: still waiting after 60 s (killed)"; return; }
  expect "$_what: exit" "$_rc" "$_want"
}
cmd "diagnose, the folder as written" 0 "$DT" diagnose "$W/l" --compare "$W/h"
cmd "plot tsa, the folder as written" 0 "$DT" plot "$W/l" dte --out "$W/ok.png" --kind tsa
cmd "plot envelope, the folder as written" 0 "$DT" plot "$W/l" y2_ddot --out "$W/ok.png" --kind envelope
cmd "plot spectrum, the folder as written" 0 "$DT" plot "$W/l" dte --out "$W/ok.png" --kind spectrum

# fifo_case NAME FILE COMMAND...: a copy of l (and of h, as $W/b) with FILE made a FIFO in the
# run (or, with FILE b:PATH, in the baseline); COMMAND run with @R and @B standing for them
fifo_case() {
  _name=$1 _file=$2; shift 2
  rm -rf "$W/r" "$W/b"
  cp -r "$W/l" "$W/r"
  cp -r "$W/h" "$W/b"
  case $_file in b:*) _dir=$W/b; _rel=${_file#b:} ;; *) _dir=$W/r; _rel=$_file ;; esac
  rm -f "$_dir/$_rel"
  mkfifo "$_dir/$_rel"
  _args=""
  for a in "$@"; do
    case $a in @R) a=$W/r ;; @B) a=$W/b ;; esac
    _args="$_args $a"
  done
  # shellcheck disable=SC2086
  cmd "$_name" 2 $_args
  has "$_name: message" "$W/err" "$_dir/$_rel is a FIFO, not a regular file"
}
fifo_case "diagnose, job.json a FIFO" job.json "$DT" diagnose @R
fifo_case "diagnose, tsa/pinion.csv a FIFO" tsa/pinion.csv "$DT" diagnose @R
fifo_case "diagnose, tsa/wheel.csv a FIFO" tsa/wheel.csv "$DT" diagnose @R --shaft wheel
fifo_case "diagnose --compare, the baseline's tsa/pinion.csv a FIFO" b:tsa/pinion.csv "$DT" diagnose @R --compare @B
fifo_case "diagnose --compare, the baseline's job.json a FIFO" b:job.json "$DT" diagnose @R --compare @B
fifo_case "plot tsa, tsa/pinion.csv a FIFO" tsa/pinion.csv "$DT" plot @R dte --out "$W/x.png" --kind tsa
fifo_case "plot tsa --compare, the baseline's tsa/pinion.csv a FIFO" b:tsa/pinion.csv "$DT" plot @R dte --out "$W/x.png" --kind tsa --compare @B
fifo_case "plot envelope, signals/y2_ddot.csv a FIFO" signals/y2_ddot.csv "$DT" plot @R y2_ddot --out "$W/x.png" --kind envelope
fifo_case "plot spectrum, spectra/dte.json a FIFO" spectra/dte.json "$DT" plot @R dte --out "$W/x.png" --kind spectrum
fifo_case "plot, job.json a FIFO" job.json "$DT" plot @R dte --out "$W/x.png" --kind order
[ ! -e "$W/x.png" ] && ok || bad "a PNG was written from a folder with a FIFO"

# a character device (a link to /dev/null) and a folder in a file's place
rm -rf "$W/r"; cp -r "$W/l" "$W/r"
rm "$W/r/tsa/pinion.csv"; ln -s /dev/null "$W/r/tsa/pinion.csv"
cmd "diagnose, tsa/pinion.csv a link to /dev/null" 2 "$DT" diagnose "$W/r"
has "/dev/null: message" "$W/err" "$W/r/tsa/pinion.csv is a character device, not a regular file"
rm "$W/r/tsa/pinion.csv"; mkdir "$W/r/tsa/pinion.csv"
cmd "diagnose, tsa/pinion.csv a folder" 2 "$DT" diagnose "$W/r"
has "folder: message" "$W/err" "$W/r/tsa/pinion.csv is a folder, not a regular file"

echo "test_cli_fifo: $checks checks, $fails failed"
[ "$fails" = 0 ]
