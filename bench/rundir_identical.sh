#!/bin/sh
# rundir_identical: every file of drivetrain run's and drivetrain study's folders, from two
# drivetrain binaries, compared byte for byte (issue 21: a restructuring that must not move a
# byte). job.json and the study's JSON files are compared with their ids and times blanked
# ("id", "created_at", "started_at", "finished_at", "wall_seconds" and the links' id: a run's
# id is random and its times are the clock's); everything else as it is. OLD is a build of the commit before, NEW the change.
#   run    the four scenarios; local with --threads 1 (no streamer), 3, and --signals; a
#          noisy job; an odd speed (777 rpm); a point-sampled one (output.anti_alias false)
#   study  a small study with noise and replicates: table.csv, table.json, ranking.json,
#          plots/*.png and every jobs/NAME folder (job.json, tsa/); and --job-files json
# Prints one line per folder (same / DIFFERENT, with the first files that differ) and exits 1
# when any differs. The plots of drivetrain plot and of the service: bench/plots_identical.sh.
# Usage: bench/rundir_identical.sh OLD_DRIVETRAIN NEW_DRIVETRAIN
set -u
[ $# -eq 2 ] || { echo "usage: $0 OLD_DRIVETRAIN NEW_DRIVETRAIN" >&2; exit 2; }
OLD=$(realpath "$1") NEW=$(realpath "$2")
W=$(mktemp -d /tmp/dt-rundir-identical-XXXXXX)
trap 'rm -rf "$W"' EXIT INT TERM
same=0 diff=0

blank() { # a JSON file with its ids and times blanked (its links hold the id)
  sed -E -e 's/"(id|created_at|started_at|finished_at)":([[:space:]]*)"[^"]*"/"\1":\2"X"/g' \
    -e 's/"wall_seconds":([[:space:]]*)[-+.0-9eE]+/"wall_seconds":\1X/g' \
    -e 's#/v1/jobs/[0-9a-f]{32}#/v1/jobs/X#g' "$1"
}

# compare NAME A B: every file of folder A and of folder B, the lists included
compare() {
  (cd "$2" && find . -type f | sort) > "$W/l1"
  (cd "$3" && find . -type f | sort) > "$W/l2"
  bad=""
  cmp -s "$W/l1" "$W/l2" || bad="the file lists ($(diff "$W/l1" "$W/l2" | grep '^[<>]' | head -3 | tr '\n' ' '))"
  n=0
  while read -r f; do
    n=$((n + 1))
    [ -f "$3/$f" ] || continue
    case $f in
      *.json) blank "$2/$f" > "$W/a"; blank "$3/$f" > "$W/b"; cmp -s "$W/a" "$W/b" ;;
      *) cmp -s "$2/$f" "$3/$f" ;;
    esac || bad="$bad $f"
  done < "$W/l1"
  if [ -z "$bad" ] && [ "$n" -gt 0 ]; then
    same=$((same + 1)); echo "same       $1 ($n files)"
  else
    diff=$((diff + 1)); echo "DIFFERENT  $1:$(echo "$bad" | cut -c1-300)"
  fi
}

cat > "$W/noisy.json" <<'J'
{"scenario": "local", "output": {"noise": {"snr_db": 30, "seed": 7}}, "label": "noisy"}
J
cat > "$W/odd.json" <<'J'
{"scenario": "both", "params": {"engine": {"speed_rpm": 777}}, "label": "777 rpm"}
J
cat > "$W/points.json" <<'J'
{"scenario": "profile", "output": {"anti_alias": false}}
J
cat > "$W/study.json" <<'J'
{"base": {"scenario": "local", "output": {"duration": 0.5, "discard": 0.25, "noise": {"snr_db": 30}}},
 "factors": [{"path": "params.defects.local.depth", "from": 0, "to": 0.5, "count": 3},
             {"path": "params.engine.speed_rpm", "values": [800, 1200]}],
 "replicates": 2, "label": "small"}
J

# run NAME ARGS...: drivetrain run ARGS --out DIR by each binary, then compared
run() {
  name=$1; shift
  for b in old new; do
    bin=$OLD; [ $b = new ] && bin=$NEW
    "$bin" run "$@" --quiet --out "$W/$b-$name" 2> "$W/err" ||
      { echo "$b: drivetrain run $*: $(cat "$W/err")"; diff=$((diff + 1)); return; }
  done
  compare "run $name" "$W/old-$name" "$W/new-$name"
}

for s in healthy local profile both; do run "$s" --scenario "$s"; done
run local-threads1 --scenario local --threads 1
run local-threads3 --scenario local --threads 3
run local-signals --scenario local --signals dte,ftx,y2_ddot
run noisy "$W/noisy.json"
run 777rpm "$W/odd.json"
run point-sampled "$W/points.json"

for files in tsa json; do
  for b in old new; do
    bin=$OLD; [ $b = new ] && bin=$NEW
    "$bin" study "$W/study.json" --out "$W/$b-study-$files" --job-files "$files" --quiet \
      2> "$W/err" || { echo "$b: drivetrain study: $(cat "$W/err")"; diff=$((diff + 1)); }
  done
  compare "study --job-files $files" "$W/old-study-$files" "$W/new-study-$files"
done

echo "$same same, $diff different"
[ "$diff" -eq 0 ]
