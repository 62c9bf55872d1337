#!/bin/sh
# plots_identical: the PNG bytes of every plot kind, from two drivetrain binaries, compared.
# A regression check for restructurings that must not move a pixel (the plot pipeline, the
# renderer): OLD is a build of the commit before, NEW the change.
#   CLI   drivetrain run --scenario local and healthy (folders made once, by OLD), then
#         drivetrain plot A SIGNAL --kind K [options] [--compare B] by each binary;
#   HTTP  OLD serves a fresh store (bench/serve_start.sh), two jobs are submitted and their
#         plots fetched; then NEW serves that store (the same job ids, so the same legends)
#         and the same URLs are fetched again.
# Prints one line per plot (same / DIFFERENT) and exits 1 when any pair differs.
# Usage: bench/plots_identical.sh OLD_DRIVETRAIN NEW_DRIVETRAIN
set -u
[ $# -eq 2 ] || { echo "usage: $0 OLD_DRIVETRAIN NEW_DRIVETRAIN" >&2; exit 2; }
OLD=$(realpath "$1") NEW=$(realpath "$2")
cd "$(dirname "$0")/.."
. bench/serve_start.sh
W=$work
same=0 diff=0
check() { # NAME FILE1 FILE2 (an empty or missing file: that plot failed, which counts as a
  # difference, so a case that draws nothing cannot pass unseen)
  if [ -s "$2" ] && cmp -s "$2" "$3"; then same=$((same + 1)); echo "same       $1"
  else diff=$((diff + 1)); echo "DIFFERENT  $1"; fi
}

"$OLD" run --scenario local --out "$W/A" > /dev/null 2>&1 || { echo "run local failed"; exit 1; }
"$OLD" run --scenario healthy --out "$W/B" > /dev/null 2>&1 || { echo "run healthy failed"; exit 1; }

# SIGNAL and options, one plot a line; each is drawn alone and against B.
cat > "$W/cases" <<'CASES'
dte --kind time
y2_dot --kind time --from 0.6 --to 0.65 --width 640 --height 300
theta12_dot --kind time --scale db
dte --kind spectrum
dte --kind spectrum --fmin 350 --fmax 450 --scale db
ftx --kind spectrum --fmax 2000 --width 800 --height 400
dte --kind tsa
dte --kind tsa --view residual
dte --kind tsa --view difference --shaft wheel --width 640 --height 320
y2_ddot --kind envelope
y2_ddot --kind envelope --band 300,500 --scale db
dte --kind order
dte --kind order --scale db --shaft wheel
CASES
i=0
while read -r sig opts; do
  for cmpw in "" "--compare $W/B"; do
    i=$((i + 1))
    # shellcheck disable=SC2086
    "$OLD" plot "$W/A" "$sig" $opts $cmpw --out "$W/old$i.png" 2> "$W/err"
    # shellcheck disable=SC2086
    "$NEW" plot "$W/A" "$sig" $opts $cmpw --out "$W/new$i.png" 2>> "$W/err"
    check "cli  $sig $opts${cmpw:+ --compare B}" "$W/old$i.png" "$W/new$i.png"
  done
done < "$W/cases"

# HTTP: the same store served by each binary in turn.
mkdir -p "$W/db"
serve_start "$OLD" "$W/db/plots.db" "$W/serve.log" --workers 2
loc=$(submit local); hea=$(submit healthy)
wait_done "$loc"; wait_done "$hea"
cat > "$W/urls" <<URLS
dte.png?kind=time
y2_dot.png?kind=time&from=0.6&to=0.65&compare=$hea
dte.png?kind=spectrum&fmin=350&fmax=450&scale=db
dte.png?kind=spectrum&compare=$hea
dte.png?kind=tsa&compare=$hea
dte.png?kind=tsa&view=difference&shaft=wheel&width=800&height=400
y2_ddot.png?kind=envelope&band=300,500
dte.png?kind=order&scale=db&compare=$hea
URLS
i=0
while read -r u; do
  i=$((i + 1)); curl -sf -o "$W/hold$i.png" "$base/v1/jobs/$loc/plots/$u"
done < "$W/urls"
serve_stop
serve_start "$NEW" "$W/db/plots.db" "$W/serve.log" --workers 2
i=0
while read -r u; do
  i=$((i + 1)); curl -sf -o "$W/hnew$i.png" "$base/v1/jobs/$loc/plots/$u"
  check "http $(echo "$u" | sed "s/$hea/B/")" "$W/hold$i.png" "$W/hnew$i.png"
done < "$W/urls"
serve_stop
echo "$same same, $diff different"
[ "$diff" -eq 0 ]
