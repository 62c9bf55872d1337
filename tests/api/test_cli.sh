#!/bin/sh
# test_cli: drivetrain run / modal / plot end to end.
#   bad input -> exit 2, every bad field by JSON path on stderr, nothing written;
#   a short job -> job.json, 51 signals/NAME.csv (header t,NAME, one row per sample) and
#   51 spectra/NAME.json (parsed back by test_api --json-check); re-running replaces a previous
#   run folder; a foreign non-empty folder is refused; modal prints modes; plot draws a PNG of
#   the asked size from the run folder and names a bad option.
# usage: test_cli.sh DRIVETRAIN TEST_API
set -u
DT=$1
JC=$2
W=$(mktemp -d "${TMPDIR:-/tmp}/test_cli.XXXXXX")
trap 'rm -rf "$W"' EXIT
fails=0
checks=0
ok() { checks=$((checks + 1)); }
bad() { checks=$((checks + 1)); fails=$((fails + 1)); echo "test_cli: FAIL: $*" >&2; }
expect() { # expect WHAT GOT WANT
  if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi
}
nothing_written() {
  if [ -e "$W/out" ] || ls "$W" | grep -q '^out\.'; then bad "$1: something was written"; else ok; fi
}

# --- bad input: several bad fields at once, each listed by path --------------------------
cat > "$W/bad.json" <<'J'
{"scenario": "local", "params": {"engine": {"Tpp": 250}, "masses": {"mb1": -1}},
 "output": {"discard": 9}}
J
"$DT" run "$W/bad.json" --out "$W/out" 2> "$W/err"
expect "bad job exit" $? 2
grep -q 'params.engine.Tpp' "$W/err" && ok || bad "unknown field not listed"
grep -q 'params.masses.mb1' "$W/err" && ok || bad "out-of-range field not listed"
grep -q 'output.discard' "$W/err" && ok || bad "output.discard not listed"
nothing_written "bad job"

# range errors only (422), tooth >= Z12, non-integer Z12
echo '{"scenario":"local","params":{"gear":{"Z12":30.5},"defects":{"local":{"tooth":40}}}}' > "$W/bad2.json"
"$DT" run "$W/bad2.json" --out "$W/out" 2> "$W/err"
expect "422 job exit" $? 2
grep -q 'params.gear.Z12' "$W/err" && ok || bad "Z12 not listed"
grep -q 'params.defects.local.tooth' "$W/err" && ok || bad "tooth not listed"
nothing_written "422 job"

# malformed JSON on stdin, with the byte offset (cJSON points at the second comma or just after)
printf '{"scenario": "local",, }' | "$DT" run - --out "$W/out" 2> "$W/err"
expect "malformed exit" $? 2
grep -q 'byte 2[12]' "$W/err" && ok || bad "malformed: no byte offset: $(cat "$W/err")"
nothing_written "malformed"

# NaN-like string, bad scenario name, usage errors
echo '{"params":{"gear":{"ks":"NaN"}}}' | "$DT" run - --out "$W/out" 2> "$W/err"
expect "NaN string exit" $? 2
grep -q 'params.gear.ks' "$W/err" && ok || bad "NaN path not listed"
"$DT" run --scenario broken --out "$W/out" 2> "$W/err"
expect "bad scenario exit" $? 2
grep -q 'scenario' "$W/err" && ok || bad "scenario not listed"
"$DT" run --scenario local 2> /dev/null
expect "no --out exit" $? 2
"$DT" run "$W/missing.json" --out "$W/out" 2> /dev/null
expect "missing file exit" $? 2
nothing_written "usage errors"
"$DT" run --help > "$W/help"
expect "help exit" $? 0
grep -q -- '--out' "$W/help" && ok || bad "help text"

# --- a short job ----------------------------------------------------------------------------
cat > "$W/job.json" <<'J'
{"scenario": "local", "output": {"duration": 0.3, "discard": 0.1, "sample_rate": 10000},
 "label": "short local"}
J
"$DT" run "$W/job.json" --out "$W/out" --quiet 2> "$W/err"
rc=$?
expect "short job exit" $rc 0
if [ $rc -eq 0 ]; then
  expect "job.json state" "$("$JC" --json-check "$W/out/job.json" state)" succeeded
  expect "job.json label" "$("$JC" --json-check "$W/out/job.json" label)" "short local"
  expect "job.json id" "$("$JC" --json-check "$W/out/job.json" id | wc -c)" 33
  expect "signal files" "$(ls "$W/out/signals" | grep -c '\.csv$')" 51
  expect "spectrum files" "$(ls "$W/out/spectra" | grep -c '\.json$')" 51
  # 2000 samples = (0.3 - 0.1) s * 10 kHz; 1001 bins
  for s in dte y2_dot thetad ftx mesh_stiffness x1 theta12_ddot slip3; do
    f="$W/out/signals/$s.csv"
    expect "$s.csv header" "$(head -n 1 "$f")" "t,$s"
    expect "$s.csv rows" "$(wc -l < "$f" | tr -d ' ')" 2001
    expect "$s.csv first t" "$(sed -n 2p "$f" | cut -d, -f1)" 0.1
    expect "$s.csv last t" "$(tail -n 1 "$f" | cut -d, -f1)" 0.2999
    j="$W/out/spectra/$s.json"
    expect "$s.json name" "$("$JC" --json-check "$j" name)" "$s"
    expect "$s.json window" "$("$JC" --json-check "$j" window)" hann
    expect "$s.json freq" "$("$JC" --json-check "$j" freq)" 1001
    expect "$s.json amplitude" "$("$JC" --json-check "$j" amplitude)" 1001
    expect "$s.json df" "$("$JC" --json-check "$j" df)" 5
  done
  # every row of every CSV has two fields
  awk -F, 'FNR > 1 && NF != 2 { bad = 1 } END { exit bad }' "$W"/out/signals/*.csv && ok || bad "CSV rows"
  # --- drivetrain plot on the run folder: a PNG of the asked size; bad options exit 2 ----
  png_size() { od -An -tu1 -j16 -N8 "$1" | awk '{print $3*256+$4 "x" $7*256+$8}'; }
  "$DT" plot "$W/out" dte --kind spectrum --out "$W/dte.png" 2> "$W/err"
  expect "plot exit" $? 0
  expect "plot PNG signature" "$(od -An -tx1 -N8 "$W/dte.png" | tr -d ' ')" 89504e470d0a1a0a
  expect "plot default size" "$(png_size "$W/dte.png")" 1200x600
  "$DT" plot "$W/out" y2_dot --from 0.15 --to 0.2 --width 640 --height 300 --out "$W/y2.png" 2> "$W/err"
  expect "plot time window exit" $? 0
  expect "plot asked size" "$(png_size "$W/y2.png")" 640x300
  for args in "dte --kind bode:kind" "dte --fmin 5:fmin" "dte --kind spectrum --to 1:to" \
              "dte --width 20:width" "nosuch:nosuch" "dte --from 5 --to 6:no samples"; do
    a=${args%%:*}; want=${args#*:}
    # shellcheck disable=SC2086
    "$DT" plot "$W/out" $a --out "$W/bad.png" 2> "$W/err"
    expect "plot $a exit" $? 2
    grep -q -- "$want" "$W/err" && ok || bad "plot $a: message does not name $want: $(cat "$W/err")"
  done
  "$DT" plot "$W/missing" dte --out "$W/bad.png" 2> /dev/null
  expect "plot missing folder exit" $? 2
  "$DT" plot "$W/out" dte 2> /dev/null
  expect "plot without --out exit" $? 2
  [ ! -e "$W/bad.png" ] && ok || bad "a failed plot wrote its file"
  [ -z "$(ls "$W" | grep 'png\.tmp')" ] && ok || bad "leftover temporary PNG"
  # re-running into a previous run folder replaces it
  "$DT" run --scenario healthy --out "$W/out" --quiet 2> "$W/err" < /dev/null &&
    [ "$("$JC" --json-check "$W/out/job.json" state)" = succeeded ] &&
    grep -q '"scenario":	"healthy"' "$W/out/job.json" && ok || bad "re-run into a run folder"
  [ -z "$(ls "$W" | grep '^out\.')" ] && ok || bad "leftover temporary folders: $(ls "$W")"
fi

# --- the measurement chain (DIAGNOSTICS.md 8) through the job file ---------------------------
# the short job above is anti-aliased by default: its input says so, its spectra mark the
# transition band [0.45 fs, fs/2] = [4500, 5000] Hz
grep -q '"anti_alias":	true' "$W/out/job.json" 2> /dev/null && ok ||
  bad "job.json input lacks anti_alias true"
# a sample rate so low that fm = 400 Hz > 0.45 fs = 270 Hz: the job runs, the warning names
# every line past 0.45 fs, the spectra mark [270, 300]
echo '{"output":{"duration":0.6,"discard":0.1,"sample_rate":600}}' > "$W/low.json"
"$DT" run "$W/low.json" --out "$W/low" --quiet 2> "$W/err"
expect "low sample rate exit" $? 0
grep -q 'warning: aliasing: fm = 400 Hz, 2fm = 800 Hz, 3fm = 1200 Hz, fm + 3fp = 440 Hz are at or above 0.45 x output.sample_rate = 270 Hz (output.sample_rate 600 Hz): the anti-alias filter attenuates them' "$W/err" &&
  ok || bad "low rate warning: $(cat "$W/err")"
grep -q '"transition_band":\[270,300\]}$' "$W/low/spectra/y2_ddot.json" 2> /dev/null && ok ||
  bad "low rate spectrum: no transition_band [270,300]"
expect "low rate: summary.warnings" "$(grep -c 'at or above 0.45 x output.sample_rate' "$W/low/job.json")" 1
# output.anti_alias false: no band, the warning of a point-sampled record (at or above Nyquist)
echo '{"output":{"duration":0.6,"discard":0.1,"sample_rate":600,"anti_alias":false}}' > "$W/lowp.json"
"$DT" run "$W/lowp.json" --out "$W/lowp" --quiet 2> "$W/err"
expect "point-sampled low rate exit" $? 0
grep -q 'warning: aliasing: fm = 400 Hz, 2fm = 800 Hz, 3fm = 1200 Hz, fm + 3fp = 440 Hz are at or above the Nyquist frequency 300 Hz' "$W/err" &&
  ok || bad "point-sampled warning: $(cat "$W/err")"
grep -q 'transition_band' "$W/lowp/spectra/y2_ddot.json" && bad "point-sampled spectrum has a transition band" || ok
grep -q '"anti_alias":	false' "$W/lowp/job.json" && ok || bad "job.json input lacks anti_alias false"
# the two are not compared: exit 2, saying why
"$DT" diagnose "$W/low" --compare "$W/lowp" > /dev/null 2> "$W/err"
expect "diagnose across chains exit" $? 2
grep -q 'a point-sampled and an anti-aliased record are not comparable' "$W/err" && ok ||
  bad "diagnose across chains: $(cat "$W/err")"
# a folder written before the chain (its input names no anti_alias) reads as point-sampled:
# comparable with lowp, not with low
cp -r "$W/lowp" "$W/old"
sed -z 's/,\n[[:space:]]*"anti_alias":[[:space:]]*false//' "$W/lowp/job.json" > "$W/old/job.json"
grep -q 'anti_alias' "$W/old/job.json" && bad "old job.json still names anti_alias" || ok
"$DT" diagnose "$W/old" --compare "$W/lowp" > /dev/null 2> "$W/err"
expect "diagnose old folder against point-sampled exit" $? 0
"$DT" diagnose "$W/low" --compare "$W/old" > /dev/null 2> "$W/err"
expect "diagnose old folder against anti-aliased exit" $? 2
# not a boolean: exit 2 naming the path, nothing written
echo '{"output":{"anti_alias":"yes"}}' > "$W/aa.json"
"$DT" run "$W/aa.json" --out "$W/aa" --quiet 2> "$W/err"
expect "anti_alias not a boolean exit" $? 2
grep -q 'output.anti_alias: expected a boolean, got a string' "$W/err" && ok || bad "anti_alias message: $(cat "$W/err")"
[ ! -e "$W/aa" ] && ok || bad "an invalid job wrote its folder"
# a spectrum plot of the anti-aliased run (the band shaded) and of the point-sampled one
"$DT" plot "$W/low" y2_ddot --kind spectrum --out "$W/low.png" 2> "$W/err"
expect "plot of the low rate run exit" $? 0
"$DT" plot "$W/lowp" y2_ddot --kind spectrum --out "$W/lowp.png" 2> "$W/err"
expect "plot of the point-sampled run exit" $? 0

# --scenario with a file replaces the file's scenario and keeps every number exact
printf '{"scenario":"healthy","params":{"engine":{"Tp":300.00000000000006}},"output":{"duration":0.15,"discard":0.1}}' > "$W/exact.json"
"$DT" run "$W/exact.json" --scenario local --out "$W/exact" --quiet 2> "$W/err"
expect "scenario + file exit" $? 0
grep -q '"scenario":	"local"' "$W/exact/job.json" 2> /dev/null && ok || bad "--scenario did not replace the file's"
grep -q '"Tp":	300.00000000000006' "$W/exact/job.json" 2> /dev/null && ok || bad "number not kept exact"

# missing parent folders of DIR are made (as mkdir -p)
"$DT" run --scenario healthy --out "$W/deep/er/run" --quiet < /dev/null 2> "$W/err"
expect "nested DIR exit" $? 0
[ -f "$W/deep/er/run/job.json" ] && ok || bad "nested DIR: no job.json: $(cat "$W/err")"

# a foreign non-empty folder is refused, untouched
mkdir -p "$W/foreign" && echo keep > "$W/foreign/file"
"$DT" run --scenario healthy --out "$W/foreign" 2> /dev/null
expect "foreign folder exit" $? 2
expect "foreign folder kept" "$(ls "$W/foreign")" file

# --- modal ----------------------------------------------------------------------------------
"$DT" modal > "$W/modal.txt" 2> "$W/err"
expect "modal exit" $? 0
grep -q 'freq_hz' "$W/modal.txt" && ok || bad "modal table header"
"$DT" modal --json > "$W/modal.json" 2> "$W/err"
expect "modal --json exit" $? 0
n=$("$JC" --json-check "$W/modal.json" modes)
[ "${n:-0}" -ge 8 ] 2> /dev/null && ok || bad "modal --json modes: $n"
"$DT" modal "$W/bad.json" > /dev/null 2> "$W/err"
expect "modal bad job exit" $? 2

# --- study: writes only into a new or an empty folder, never through a link ---------------
printf '{"factors":[{"path":"params.defects.local.depth","values":[0,0.3]}]}' > "$W/study.json"
mkdir -p "$W/sfull" && echo mine > "$W/sfull/notes.txt" && ln -s sfull "$W/slink"
"$DT" study "$W/study.json" --out "$W/sfull" 2> "$W/err"
expect "study into a non-empty folder exit" $? 2
grep -q "not empty" "$W/err" && ok || bad "study non-empty folder: $(cat "$W/err")"
expect "study: the user's file kept" "$(ls "$W/sfull"):$(cat "$W/sfull/notes.txt")" "notes.txt:mine"
"$DT" study "$W/study.json" --out "$W/slink" 2> "$W/err"
expect "study through a symbolic link exit" $? 2
grep -q "symbolic link" "$W/err" && ok || bad "study link: $(cat "$W/err")"

# --- serve: a --db URL is a database, never made into folders ------------------------------
# PostgreSQL that is not there: exit 1 naming where, without the password.
(cd "$W" && "$DT" serve --db 'postgresql://u:secretpw@127.0.0.1:1/drivetrain' \
   --listen 127.0.0.1:0 > /dev/null 2> "$W/err")
expect "serve --db postgresql:// (nothing listening) exit" $? 1
grep -q "cannot connect to PostgreSQL at 127.0.0.1:1/drivetrain" "$W/err" && ok ||
  bad "postgresql URL: $(cat "$W/err")"
grep -q secretpw "$W/err" && bad "the password is in the message: $(cat "$W/err")" || ok
(cd "$W" && DRIVETRAIN_DB='mysql://x/y' "$DT" serve --listen 127.0.0.1:0 > /dev/null 2> "$W/err")
expect "serve DRIVETRAIN_DB=mysql:// exit" $? 2
grep -q "scheme no store speaks" "$W/err" && ok || bad "mysql URL: $(cat "$W/err")"
[ ! -e "$W/postgresql:" ] && [ ! -e "$W/mysql:" ] && ok || bad "a URL became folders"

# --- the CSVs made during the simulation (streamer, unnamed files linked in) equal the ones
# the writers make after it (--threads 1: no streamer), byte for byte; also with noise on
# (the record changes at its end, so nothing may be formatted early) and on a record too short
# for one batch of the streamer's reports
for job in '{"output":{"duration":0.25,"discard":0.05}}' \
           '{"output":{"duration":0.25,"discard":0.05,"noise":{"snr_db":20,"seed":3}}}' \
           '{"output":{"duration":0.03,"discard":0.01}}'; do
  echo "$job" > "$W/stream.json"
  "$DT" run "$W/stream.json" --threads 1 --out "$W/s1" --quiet 2> "$W/err" &&
    "$DT" run "$W/stream.json" --threads 2 --out "$W/s2" --quiet 2>> "$W/err"
  expect "streamed run exit ($job)" $? 0
  diff -r -x job.json "$W/s1" "$W/s2" > "$W/diff" 2>&1 && ok ||
    bad "streamed CSVs differ from the writers' ($job): $(head -3 "$W/diff")"
  expect "streamed CSVs ($job)" "$(ls "$W/s2/signals" | wc -l)" 51
  rm -rf "$W/s1" "$W/s2"
done
ls -a "$W" | grep -q '^\.drivetrain-run-' && bad "a temporary folder was left" || ok

# --- --signals: only those CSVs and spectra, the same bytes as a whole run's; a bad list is
# refused before anything runs, naming what is wrong
echo '{"output":{"duration":0.25,"discard":0.05}}' > "$W/sel.json"
"$DT" run "$W/sel.json" --out "$W/all" --quiet 2> "$W/err"
expect "whole run exit" $? 0
for t in 1 2; do
  "$DT" run "$W/sel.json" --signals dte,theta3_ddot --threads $t --out "$W/sel" --quiet 2> "$W/err"
  expect "--signals exit (threads $t)" $? 0
  expect "--signals CSVs (threads $t)" "$(ls "$W/sel/signals" | tr '\n' ' ')" "dte.csv theta3_ddot.csv "
  expect "--signals spectra (threads $t)" "$(ls "$W/sel/spectra" | tr '\n' ' ')" "dte.json theta3_ddot.json "
  for f in signals/dte.csv signals/theta3_ddot.csv spectra/dte.json spectra/theta3_ddot.json \
           tsa/pinion.csv; do
    cmp -s "$W/all/$f" "$W/sel/$f" && ok || bad "--signals: $f differs from the whole run's"
  done
  rm -rf "$W/sel"
done
"$DT" run "$W/sel.json" --signals dte,nope --out "$W/refused" 2> "$W/err"
expect "--signals unknown exit" $? 2
grep -q "unknown signal 'nope'" "$W/err" && ok || bad "--signals unknown: $(cat "$W/err")"
"$DT" run "$W/sel.json" --signals 'dte,' --out "$W/refused" 2> "$W/err"
expect "--signals empty name exit" $? 2
grep -q "an empty name" "$W/err" && ok || bad "--signals empty name: $(cat "$W/err")"
[ ! -e "$W/refused" ] && ok || bad "--signals refused: something was written"
# a run of a few signals is a previous run: a whole run replaces it
"$DT" run "$W/sel.json" --signals ftx --out "$W/all" --quiet 2> "$W/err"
expect "--signals over a previous run exit" $? 0
expect "--signals replaced the run" "$(ls "$W/all/signals")" "ftx.csv"
rm -rf "$W/all"

echo "test_cli: $checks checks, $fails failed"
[ $fails -eq 0 ]
