#!/bin/sh
# test_cli_study: drivetrain study streams its jobs to DIR/jobs as they finish (issue 20).
#   - a small study (2 factors x 3 and 2 levels, 2 noisy replicates: 12 jobs and a matched
#     baseline per speed and replicate, 4: 16 jobs): one run folder per job (baseline-B, job-J), nothing temporary left; a folder is what `drivetrain run`
#     writes for the same body (its job.json's input): tsa/ byte for byte, job.json equal
#     but for the id, the times, the links and the solver's wall seconds; diagnose prints the
#     same for both; the table's cells are the run's summary values (relative 1e-12);
#   - --job-files json (job.json only) and none (no folders): the same table, ranking, plots;
#   - identical jobs run once: the baseline equal to a design point gives two folders with
#     the same TSA files (a healthy speed study: 2 points, 2 matched baselines, 2 computed);
#   - SIGTERM in the middle of a 201-job study: status 143, "stopped (SIGTERM) after K of
#     201 jobs; the finished ones are in DIR/jobs", K whole folders (each diagnoses, one equal
#     to its run), STOPPED and table.partial.csv (K rows) say so, no table.csv, nothing
#     temporary. The waits are hang guards (timeout), never what is checked.
# usage: test_cli_study.sh DRIVETRAIN
set -u
DT=$1
W=$(mktemp -d "${TMPDIR:-/tmp}/test_cli_study.XXXXXX")
trap 'rm -rf "$W"' EXIT
fails=0
checks=0
ok() { checks=$((checks + 1)); }
bad() { checks=$((checks + 1)); fails=$((fails + 1)); echo "test_cli_study: FAIL: $*" >&2; }
expect() { if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi; }
has() { if grep -qF -- "$3" "$2"; then ok; else bad "$1: '$3' not in: $(head -c 400 "$2")"; fi; }
command -v jq >/dev/null || { echo "test_cli_study: skipped: no jq"; exit 77; }

# leftovers DIR: what a study must not leave (temporary folders, its records file)
leftovers() { (ls -a "$1"; ls -a "$1/jobs") | grep -E '^\.tmp-|^\.study-rows$' || true; }
# strip JOB.json: the job object without what differs between two runs of one body
strip() { jq -S 'del(.id, .created_at, .started_at, .finished_at, .links, .summary.solver.wall_seconds)' "$1"; }
# cell CSV ROW COLUMN: the value of COLUMN in the row whose first field is ROW
cell() {
  awk -F, -v r="$2" -v c="$3" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == c) k = i; next }
                               $1 == r { print $k }' "$1"
}
close_to() { # WHAT GOT WANT: |got - want| <= 1e-12 |want|
  if awk -v g="$2" -v w="$3" 'BEGIN { d = g - w; if (d < 0) d = -d; a = w < 0 ? -w : w;
                                    exit !(g != "" && d <= 1e-12 * a) }'; then ok
  else bad "$1: got '$2', want '$3'"; fi
}
# same_as_run WHAT DIR: the folder is drivetrain run's for its body
same_as_run() {
  rm -rf "$W/ref"
  jq '.input' "$2/job.json" > "$W/in.json"
  "$DT" run "$W/in.json" --out "$W/ref" --quiet --signals dte; expect "$1: run exit" $? 0
  expect "$1: tsa files" "$(ls "$2/tsa")" "$(ls "$W/ref/tsa")"
  for f in "$W/ref"/tsa/*.csv; do
    [ -e "$f" ] || { bad "$1: no TSA file to compare"; continue; }
    cmp -s "$f" "$2/tsa/$(basename "$f")" && ok || bad "$1: tsa/$(basename "$f") differs from run's"
  done
  strip "$W/ref/job.json" > "$W/a.json"; strip "$2/job.json" > "$W/b.json"
  cmp -s "$W/a.json" "$W/b.json" && ok ||
    bad "$1: job.json differs from run's: $(diff "$W/a.json" "$W/b.json" | head -6)"
  id=$(jq -r .id "$2/job.json")
  "$DT" diagnose "$2" > "$W/d1"; expect "$1: diagnose exit" $? 0
  "$DT" diagnose "$W/ref" | sed "s/^$(jq -r .id "$W/ref/job.json")/$id/" > "$W/d2"
  cmp -s "$W/d1" "$W/d2" && ok || bad "$1: diagnose differs from the run's: $(diff "$W/d1" "$W/d2" | head -4)"
}

echo "== a small study"
cat > "$W/small.json" <<'J'
{"base": {"scenario": "local", "output": {"duration": 0.5, "discard": 0.25, "noise": {"snr_db": 30}}},
 "factors": [{"path": "params.defects.local.depth", "from": 0, "to": 0.5, "count": 3},
             {"path": "params.engine.speed_rpm", "values": [800, 1200]}],
 "replicates": 2, "label": "small"}
J
"$DT" study "$W/small.json" --out "$W/s" --quiet; expect "small study exit" $? 0
expect "small study: folders" "$(ls "$W/s/jobs" | sort | tr '\n' ' ')" \
  "baseline-0 baseline-1 baseline-2 baseline-3 job-0 job-1 job-10 job-11 job-2 job-3 job-4 job-5 job-6 job-7 job-8 job-9 "
expect "small study: table rows" "$(wc -l < "$W/s/table.csv" | tr -d ' ')" 17
# matched baselines: baseline-B is speed B / 2 (800, 1200), replicate B % 2 + 1; a point's
# matched_baseline is its speed's
expect "small study: baseline-2 speed" "$(jq -r .input.params.engine.speed_rpm "$W/s/jobs/baseline-2/job.json")" 1200
expect "small study: baseline-1 seed" "$(jq -r .input.output.noise.seed "$W/s/jobs/baseline-1/job.json")" 2
expect "small study: baseline-3 depth" "$(jq -r .input.params.defects.local "$W/s/jobs/baseline-3/job.json")" null
expect "small study: job-2 matched" "$(cell "$W/s/table.csv" job-2 matched_baseline)" 1
expect "small study: job-9 matched" "$(cell "$W/s/table.csv" job-9 matched_baseline)" 0
expect "small study: baseline-3 matched" "$(cell "$W/s/table.csv" baseline-3 matched_baseline)" 1
expect "small study: leftovers" "$(leftovers "$W/s")" ""
[ ! -e "$W/s/STOPPED" ] && ok || bad "small study: STOPPED written by a finished study"
for j in job-5 baseline-1 job-11; do
  same_as_run "small $j" "$W/s/jobs/$j"
  for c in dte.rms dte.pinion.fm4 x1.kurtosis; do
    sig=${c%%.*} rest=${c#*.}
    want=$(jq -r ".summary.indicators.$sig.$rest" "$W/ref/job.json")
    close_to "small $j: table $c" "$(cell "$W/s/table.csv" "$j" "$c")" "$want"
  done
done

# The ranking against matched baselines (issue 23): 2 of them; the depth-0 points (0 and 1,
# one per speed) read |change_db| < 1 on every ranked indicator; dte pinion er detects from the
# smallest depth at which, from the table alone, both replicates of a point lie above both of
# its matched baseline's (auc 1) and the medians differ by 1 dB or more.
expect "small ranking: matched baselines" "$(jq .matched_baselines "$W/s/ranking.json")" 2
expect "small ranking: channels" "$(jq -r .channels "$W/s/ranking.json")" measured
expect "small ranking: depth-0 changes of 1 dB or more" \
  "$(jq '[.ranking[] | .change_db[0:2][] | select(. != null and (. >= 1 or . <= -1))] | length' "$W/s/ranking.json")" 0
expect "small ranking: no internal channel" \
  "$(jq '[.ranking[] | select(.signal == "engine_torque" or .signal == "mesh_stiffness")] | length' "$W/s/ranking.json")" 0
want_from=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "dte.pinion.er") k = i;
                                  if ($i == "params.defects.local.depth") dc = i }; next }
  $3 == 1 { b = $5; if (!(b in bmax) || bmax[b] < $k) bmax[b] = $k; bs[b] += $k; next }
  { split($1, a, "-"); p = int(a[2] / 2); # job-J: point J / 2 (2 replicates)
    if (!(p in pmin) || pmin[p] > $k) pmin[p] = $k; ps[p] += $k; m[p] = $5; d[p] = $dc }
  END { best = ""; for (p in ps) { b = m[p]; db = 20 * log(ps[p] / bs[b]) / log(10);
          if (pmin[p] > bmax[b] && (db >= 1 || db <= -1) && (best == "" || d[p] < best)) best = d[p] }
        print best }' "$W/s/table.csv")
expect "small ranking: dte pinion er detects_from" \
  "$(jq '.ranking[] | select(.signal == "dte" and .shaft == "pinion" and .indicator == "er") | .detects_from' "$W/s/ranking.json")" "$want_from"

"$DT" study "$W/small.json" --out "$W/s-all" --quiet --job-files none --channels all
expect "--channels all exit" $? 0
expect "--channels all: channels" "$(jq -r .channels "$W/s-all/ranking.json")" all
[ "$(jq '.ranking | length' "$W/s-all/ranking.json")" -gt "$(jq '.ranking | length' "$W/s/ranking.json")" ] &&
  ok || bad "--channels all ranks no more entries than the measured channels"
"$DT" study "$W/small.json" --out "$W/s-bad" --channels some 2> "$W/err"; expect "--channels some" $? 2
has "--channels some: message" "$W/err" "--channels"

echo "== --job-files json and none: the same table, ranking and plots"
for m in json none; do
  "$DT" study "$W/small.json" --out "$W/s-$m" --quiet --job-files $m; expect "--job-files $m exit" $? 0
  for f in table.csv table.json ranking.json $(cd "$W/s" && ls plots/*); do
    cmp -s "$W/s/$f" "$W/s-$m/$f" && ok || bad "--job-files $m: $f differs"
  done
done
expect "--job-files json: a folder" "$(ls "$W/s-json/jobs/job-5")" "job.json"
"$DT" diagnose "$W/s-json/jobs/job-5" > /dev/null; expect "--job-files json: diagnose" $? 0
[ ! -e "$W/s-none/jobs" ] && ok || bad "--job-files none made jobs/"
"$DT" study "$W/small.json" --out "$W/s-bad" --job-files all 2> "$W/err"; expect "--job-files all" $? 2
has "--job-files all: message" "$W/err" "--job-files wants tsa, json or none, not 'all'"

echo "== identical jobs"
echo '{"base":{"output":{"duration":0.3,"discard":0.1}},"factors":[{"path":"params.engine.speed_rpm","values":[800,1000]}]}' > "$W/dup.json"
"$DT" study "$W/dup.json" --out "$W/d" 2> "$W/dup.err"; expect "dup study exit" $? 0
has "dup study: computed once" "$W/dup.err" "4 jobs (2 computed once for identical ones)"
cmp -s "$W/d/jobs/baseline-0/tsa/pinion.csv" "$W/d/jobs/job-0/tsa/pinion.csv" && ok ||
  bad "dup study: baseline-0 and job-0 (the same physics) differ"
cmp -s "$W/d/jobs/baseline-1/tsa/pinion.csv" "$W/d/jobs/job-1/tsa/pinion.csv" && ok ||
  bad "dup study: baseline-1 and job-1 (1000 rpm both) differ"
expect "dup study: ids" "$(jq -r .id "$W/d/jobs/baseline-0/job.json") $(jq -r .id "$W/d/jobs/job-0/job.json")" "baseline-0 job-0"
same_as_run "dup job-0" "$W/d/jobs/job-0"

echo "== SIGTERM mid-study"
echo '{"base":{"scenario":"local","output":{"duration":0.3,"discard":0.1}},"factors":[{"path":"params.defects.local.depth","from":0,"to":0.5,"count":200}]}' > "$W/long.json"
"$DT" study "$W/long.json" --out "$W/t" --quiet 2> "$W/t.err" &
pid=$!
i=0
until [ "$(ls "$W/t/jobs" 2>/dev/null | wc -l)" -ge 6 ] || ! kill -0 $pid 2>/dev/null; do
  i=$((i + 1)); [ $i -lt 6000 ] || break
  sleep 0.02
done
kill -TERM $pid
rc=0; wait $pid || rc=$?
n=$(ls "$W/t/jobs" | grep -vc '^\.')
if [ "$n" -ge 201 ]; then
  bad "the study finished before the signal: the stop is not tested"
else
  expect "stopped: status" "$rc" 143
  has "stopped: message" "$W/t.err" "stopped (SIGTERM) after $n of 201 jobs; the finished ones are in $W/t/jobs"
  has "stopped: STOPPED" "$W/t/STOPPED" "after $n of 201 jobs"
  expect "stopped: partial table rows" "$(wc -l < "$W/t/table.partial.csv" | tr -d ' ')" $((n + 1))
  expect "stopped: leftovers" "$(leftovers "$W/t")" ""
  [ ! -e "$W/t/table.csv" ] && [ ! -e "$W/t/ranking.json" ] && ok || bad "stopped: a table or ranking of a study not done"
  for d in "$W/t/jobs"/*; do
    "$DT" diagnose "$d" > /dev/null 2> "$W/err" && ok || bad "stopped: diagnose $d: $(cat "$W/err")"
  done
  same_as_run "stopped, $(ls "$W/t/jobs" | grep job- | head -n 1)" "$W/t/jobs/$(ls "$W/t/jobs" | grep job- | head -n 1)"
  echo "   stopped after $n of 201 jobs"
fi

echo "test_cli_study: $checks checks, $fails failed"
[ "$fails" = 0 ]
