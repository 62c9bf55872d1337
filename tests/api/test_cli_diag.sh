#!/bin/sh
# test_cli_diag: drivetrain run's TSA files, drivetrain diagnose and plot --kind tsa|envelope|order.
#   run writes tsa/pinion.csv (header angle_deg + 51 signals, one row per point: fs/fp = 1500)
#   and tsa/wheel.csv; diagnose prints the table (damaged tooth 7 -> dte peak on pitch 7 or 8),
#   --json and --compare work; PNGs of the asked size; bad options exit 2 naming them.
# usage: test_cli_diag.sh DRIVETRAIN
set -u
DT=$1
W=$(mktemp -d "${TMPDIR:-/tmp}/test_cli_diag.XXXXXX")
trap 'rm -rf "$W"' EXIT
fails=0
checks=0
ok() { checks=$((checks + 1)); }
bad() { checks=$((checks + 1)); fails=$((fails + 1)); echo "test_cli_diag: FAIL: $*" >&2; }
expect() { if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi; }

echo '{"output":{"duration":1.0}}' > "$W/h.json"
echo '{"scenario":"local","params":{"defects":{"local":{"tooth":7}}},"output":{"duration":1.0}}' > "$W/l.json"
echo '{"params":{"engine":{"speed_rpm":1200}},"output":{"duration":1.0}}' > "$W/f.json"
"$DT" run "$W/h.json" --out "$W/h" --quiet; expect "run healthy" $? 0
"$DT" run "$W/l.json" --out "$W/l" --quiet; expect "run local" $? 0
"$DT" run "$W/f.json" --out "$W/f" --quiet; expect "run 1200 rpm" $? 0

expect "pinion rows" "$(wc -l < "$W/l/tsa/pinion.csv" | tr -d ' ')" 1501
expect "wheel rows" "$(wc -l < "$W/l/tsa/wheel.csv" | tr -d ' ')" 2251
expect "pinion columns" "$(head -1 "$W/l/tsa/pinion.csv" | tr ',' '\n' | wc -l | tr -d ' ')" 52
expect "first column" "$(head -1 "$W/l/tsa/pinion.csv" | cut -d, -f1)" angle_deg

"$DT" diagnose "$W/l" > "$W/out" 2> "$W/err"; expect "diagnose" $? 0
tooth=$(awk '$1 == "dte" {print $NF}' "$W/out")
if [ "$tooth" = 7 ] || [ "$tooth" = 8 ]; then ok; else bad "dte tooth '$tooth', want 7 or 8"; fi
# a row per signal, the header lines and the note on the inputs
expect "diagnose rows" "$(grep -c . "$W/out")" 54
# inputs are not responses (DIAGNOSTICS.md 1): no TSA indicators (fm0 and tooth '-'), rms kept
for s in engine_torque profile_error mesh_stiffness; do
  expect "diagnose $s fm0 and tooth" "$(awk -v s=$s '$1 == s {print $6, $NF}' "$W/out")" "- -"
done
expect "diagnose engine_torque rms" "$(awk '$1 == "engine_torque" {print ($2 == "-")}' "$W/out")" 0
grep -q 'inputs of the model, not responses' "$W/out" && ok || bad "diagnose: no note on the inputs"
"$DT" diagnose "$W/l" --json > "$W/out.json"; expect "diagnose --json" $? 0
grep -q '"fm4"' "$W/out.json" && ok || bad "--json has no fm4"
"$DT" diagnose "$W/l" --compare "$W/h" > "$W/cmp"; expect "diagnose --compare" $? 0
expect "ranking rows" "$(grep -c '^ *[0-9][0-9]*  ' "$W/cmp")" 20
"$DT" diagnose "$W/l" --compare "$W/h" --json > "$W/cmp.json"; expect "compare --json" $? 0
grep -q '"ranking"' "$W/cmp.json" && ok || bad "compare --json has no ranking"
grep -q '"snr_db":[[:space:]]*40' "$W/cmp.json" && ok || bad "compare --json has no snr_db 40"
head -3 "$W/out" | grep -q ' m8a .* ser ' && ok || bad "the table leaves out m8a or ser"
grep -q 'at 40 dB SNR' "$W/cmp" && ok || bad "compare text does not say its SNR"
if awk 'NR > 2 && $3 == "internal"' "$W/cmp" | grep -q .; then bad "internal signal ranked by default"; else ok; fi
"$DT" diagnose "$W/l" --compare "$W/h" --snr-db 20 --channels all --json > "$W/all.json"
expect "compare --channels all" $? 0
grep -q '"channels":[[:space:]]*"all"' "$W/all.json" && ok || bad "--channels all not in the answer"
grep -q '"snr_db":[[:space:]]*20' "$W/all.json" && ok || bad "--snr-db 20 not in the answer"
grep -q '"sensor":[[:space:]]*"internal"' "$W/all.json" && ok || bad "--channels all ranks no internal signal"
"$DT" diagnose "$W/l" --compare "$W/h" --snr-db abc 2> "$W/err"; expect "bad snr" $? 2
grep -q 'snr_db' "$W/err" && ok || bad "bad snr not named"
"$DT" diagnose "$W/l" --compare "$W/h" --snr-db 250 2> "$W/err"; expect "snr out of range" $? 2
"$DT" diagnose "$W/l" --compare "$W/h" --channels some 2> "$W/err"; expect "bad channels" $? 2
grep -q 'channels' "$W/err" && ok || bad "bad channels not named"
"$DT" diagnose "$W/l" --shaft wheel > /dev/null; expect "diagnose wheel" $? 0

"$DT" diagnose "$W/l" --shaft axle 2> "$W/err"; expect "bad shaft" $? 2
grep -q -- '--shaft' "$W/err" && ok || bad "bad shaft not named"
"$DT" diagnose "$W/nope" 2> /dev/null; expect "missing dir" $? 2
"$DT" diagnose "$W/l" --compare "$W/f" 2> "$W/err"; expect "other kinematics" $? 2
grep -q 'kinematics' "$W/err" && ok || bad "kinematics not named"

png_size() { od -An -tu1 -j16 -N8 "$1" | awk '{print ($1*16777216+$2*65536+$3*256+$4) "x" ($5*16777216+$6*65536+$7*256+$8)}'; }
"$DT" plot "$W/l" dte --out "$W/t.png" --kind tsa --compare "$W/h"; expect "plot tsa" $? 0
expect "tsa size" "$(png_size "$W/t.png")" 1200x600
"$DT" plot "$W/l" dte --out "$W/d.png" --kind tsa --view difference --shaft wheel --width 640 --height 320
expect "plot difference" $? 0
expect "difference size" "$(png_size "$W/d.png")" 640x320
"$DT" plot "$W/l" y2_ddot --out "$W/e.png" --kind envelope; expect "plot envelope" $? 0
"$DT" plot "$W/l" dte --out "$W/o.png" --kind order --scale db; expect "plot order" $? 0
"$DT" plot "$W/l" dte --out "$W/x.png" --kind tsa --view sideways 2> "$W/err"; expect "bad view" $? 2
grep -q -- 'view' "$W/err" && ok || bad "bad view not named"
"$DT" plot "$W/l" dte --out "$W/x.png" --kind envelope --band 500,300 2> "$W/err"; expect "reversed band" $? 2
grep -q 'band' "$W/err" && ok || bad "bad band not named"
"$DT" plot "$W/l" dte --out "$W/x.png" --kind envelope --band 300,15000 2> "$W/err"; expect "band outside" $? 2
[ ! -e "$W/x.png" ] && ok || bad "a PNG was written for a bad plot"
# one option parser for every kind: the spellings of plot (-o, --name=value) and --help work
# for the diagnostics kinds too; an option of another kind is refused, named
"$DT" plot "$W/l" y2_ddot -o "$W/e2.png" --kind=envelope; expect "plot envelope -o --kind=" $? 0
cmp -s "$W/e.png" "$W/e2.png" && ok || bad "-o --kind=envelope draws another PNG"
"$DT" plot "$W/l" dte --out "$W/x.png" --kind tsa --from 0.6 2> "$W/err"; expect "tsa --from" $? 2
grep -q -- '--from does not apply to --kind tsa' "$W/err" && ok || bad "tsa --from: $(cat "$W/err")"
"$DT" plot "$W/l" dte --out "$W/x.png" --kind time --band 300,500 2> "$W/err"; expect "time --band" $? 2
grep -q -- '--band' "$W/err" && ok || bad "time --band not named: $(cat "$W/err")"
[ ! -e "$W/x.png" ] && ok || bad "a PNG was written for an option of another kind"
"$DT" plot --kind order --help > "$W/help"; expect "plot --kind order --help" $? 0
for k in time spectrum tsa envelope order; do
  grep -q "^  $k " "$W/help" && ok || bad "plot --help does not list kind $k"
done

echo "test_cli_diag: $checks checks, $fails failed"
[ "$fails" = 0 ]
