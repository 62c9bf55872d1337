#!/bin/sh
# test_cli_safety: drivetrain run / plot never harm what they did not write, and refuse what
# they cannot do right (issue 10). Every case checks the user's files byte for byte (sha256),
# their modes, owners and inode numbers (stat), the exit status and the message, and that no
# temporary is left behind, as root and as an unprivileged user (setpriv, uid/gid 65534).
# Device files and mount points are made only inside a private mount namespace (unshare -m)
# on a private tmpfs, so the machine's own /dev is never touched.
#   run:  a folder with the user's files (even a job.json) is refused, untouched; a previous
#         run (marker + run's files only) is replaced, its mode kept; an empty folder (also a
#         mount point) is written in place, mode/owner/group kept; failures (a full disk) and
#         SIGTERM/SIGINT in the write phase leave nothing, not even the parents made; the real
#         cause of an unusable --out is said before simulating; long names are checked first;
#         --scenario goes through the one validation; strict JSON; 1 MiB input bound; the
#         aliasing warning; a run's job.json is taken back as its input.
#   plot: --out into a device, a symbolic link, a hard link, a file of another owner is written
#         in place; a plain file is replaced with its mode and owner; --out - is standard output;
#         folders and dangling links are refused; its own files re-spaced (JSON) or with CRLF
#         (CSV) still plot the same bytes.
#   stdout: params, modal, modal --json into /dev/full exit 1.
# usage: test_cli_safety.sh DRIVETRAIN TEST_API
set -u
DT0=$1
JC=$2
W=$(mktemp -d "${TMPDIR:-/tmp}/test_cli_safety.XXXXXX")
chmod 755 "$W"
trap 'chmod -R u+rwX "$W" 2>/dev/null; rm -rf "$W"' EXIT
fails=0
checks=0
skips=0
ok() { checks=$((checks + 1)); }
bad() { checks=$((checks + 1)); fails=$((fails + 1)); echo "test_cli_safety: FAIL: $*" >&2; }
skip() { skips=$((skips + 1)); echo "test_cli_safety: SKIP: $*"; }
expect() { # expect WHAT GOT WANT
  if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi
}
has() { # has WHAT FILE TEXT: FILE contains TEXT
  if grep -qF -- "$3" "$2"; then ok; else bad "$1: '$3' not in: $(head -c 600 "$2")"; fi
}
hasnt() {
  if grep -qF -- "$3" "$2"; then bad "$1: '$3' in: $(head -c 600 "$2")"; else ok; fi
}
# snap DIR: every entry's type, mode, owner, group, inode, links, size, and each file's sha256
snap() {
  (cd "$1" && find . -exec stat -c '%n %F %a %u %g %i %h %s' {} + | LC_ALL=C sort &&
    find . -type f -exec sha256sum {} + | LC_ALL=C sort)
}
# debris DIR: temporaries of run or plot (old and new names) left in DIR
debris() { ls -a "$1" | grep -E '^\.drivetrain-(run|plot)-|\.tmp-|\.old-' || true; }
no_debris() {
  d=$(debris "$2")
  if [ -z "$d" ]; then ok; else bad "$1: debris left in $2: $d"; fi
}
# same WHAT GOT WANT: like expect, for long texts (snap), showing only the difference
same() {
  if [ "$2" = "$3" ]; then ok; else
    bad "$1: changed: $(printf '%s\n' "$3" > "$W/want.txt"; printf '%s\n' "$2" | diff "$W/want.txt" - | head -8)"
  fi
}
is_png() { [ "$(od -An -tx1 -N8 "$1" 2>/dev/null | tr -d ' \n')" = 89504e470d0a1a0a ]; }

ROOT=0
[ "$(id -u)" = 0 ] && ROOT=1
# The binary where the unprivileged user can reach it (the build tree may not be).
mkdir "$W/bin" && cp "$DT0" "$W/bin/drivetrain" && chmod 755 "$W/bin" "$W/bin/drivetrain"
DT="$W/bin/drivetrain"
USERS="root"
if [ $ROOT = 1 ]; then
  if setpriv --reuid=65534 --regid=65534 --clear-groups "$DT" --help > /dev/null 2>&1; then
    USERS="root nobody"
  else
    skip "setpriv cannot run the binary as uid 65534: the unprivileged cases are not run"
  fi
else
  USERS="self"
  skip "not root: the root-only cases (chown, mounts, devices) are not run; the rest runs as $(id -un)"
fi
# as WHO CMD...: runs CMD as root (or self) or as uid/gid 65534
as() {
  who=$1
  shift
  if [ "$who" = nobody ]; then setpriv --reuid=65534 --regid=65534 --clear-groups "$@"
  else "$@"; fi
}
# a folder the user owns (under $W, which stays root's)
userdir() { mkdir -p "$2" && { [ "$1" != nobody ] || chown 65534:65534 "$2"; }; }

SHORT='{"scenario": "local", "output": {"duration": 0.12, "discard": 0.1, "sample_rate": 10000}, "label": "short"}'
echo "$SHORT" > "$W/short.json"
# long enough to be caught in the write phase (about 30 MB of files)
echo '{"scenario": "local", "output": {"duration": 1.6, "discard": 0.1, "sample_rate": 20000}}' > "$W/long.json"
chmod 644 "$W/short.json" "$W/long.json"

# wait_for TEST...: up to 20 s for a test(1) condition to hold (a bounded poll, not a timing)
wait_for() {
  n=0
  while ! test "$@"; do
    n=$((n + 1))
    [ $n -gt 2000 ] && return 1
    sleep 0.01
  done
  return 0
}
# wait_glob DIR PATTERN: until an entry of DIR matches PATTERN (ls -a | grep -E)
wait_glob() {
  n=0
  while ! ls -a "$1" 2> /dev/null | grep -qE "$2"; do
    n=$((n + 1))
    [ $n -gt 2000 ] && return 1
    sleep 0.01
  done
  return 0
}

for U in $USERS; do
  T="$W/$U"
  userdir "$U" "$T"
  E="$W/err-$U"
  # AS: the command prefix (no function, no subshell: $! must be drivetrain's own pid)
  AS=""
  [ "$U" = nobody ] && AS="setpriv --reuid=65534 --regid=65534 --clear-groups"
  R() { as "$U" "$DT" "$@"; }
  # mine PATH...: what root made here belongs to the user
  mine() { if [ "$U" = nobody ]; then chown -hR 65534:65534 "$@"; fi; }

  # ---- a folder with the user's own job.json and notes: refused, untouched ----------------
  userdir "$U" "$T/mywork"
  echo "$SHORT" > "$T/mywork/job.json"
  echo "my notes" > "$T/mywork/notes.txt"
  [ "$U" = nobody ] && chown 65534:65534 "$T/mywork"/*
  before=$(snap "$T/mywork")
  R run "$T/mywork/job.json" --out "$T/mywork" 2> "$E"
  expect "$U: user folder exit" $? 2
  same "$U: user folder untouched" "$(snap "$T/mywork")" "$before"
  has "$U: user folder message" "$E" "notes.txt"
  has "$U: user folder message" "$E" "Nothing was touched"
  hasnt "$U: user folder message" "$E" ".tmp-"
  no_debris "$U: user folder" "$T"
  # only a job.json: still not a run (no marker)
  rm "$T/mywork/notes.txt"
  before=$(snap "$T/mywork")
  R run "$T/mywork/job.json" --out "$T/mywork" 2> "$E"
  expect "$U: job.json-only folder exit" $? 2
  same "$U: job.json-only folder untouched" "$(snap "$T/mywork")" "$before"
  has "$U: no-marker message" "$E" ".drivetrain-run"

  # ---- a previous run is replaced; its mode kept ------------------------------------------
  cp "$W/short.json" "$T/short.json"
  [ "$U" = nobody ] && chown 65534:65534 "$T/short.json"
  R run "$T/short.json" --out "$T/prev" --quiet 2> "$E"
  expect "$U: first run exit" $? 0
  [ -f "$T/prev/.drivetrain-run" ] && ok || bad "$U: no marker written"
  expect "$U: marker format line" "$(head -n 1 "$T/prev/.drivetrain-run" 2> /dev/null)" \
    "drivetrain run folder, format 1"
  chmod 750 "$T/prev"
  R run --scenario healthy --out "$T/prev" --quiet 2> "$E"
  expect "$U: replace exit" $? 0
  expect "$U: replaced run is the new one" "$("$JC" --json-check "$T/prev/job.json" label)" ""
  grep -q '"scenario":	"healthy"' "$T/prev/job.json" && ok || bad "$U: not replaced"
  expect "$U: replaced run keeps its mode" "$(stat -c %a "$T/prev")" 750
  no_debris "$U: replace" "$T"
  # a run's own job.json fed back: its input is the job
  R run "$T/prev/job.json" --out "$T/again" --quiet 2> "$E"
  expect "$U: job.json fed back exit" $? 0
  grep -q '"scenario":	"healthy"' "$T/again/job.json" 2> /dev/null && ok || bad "$U: fed back job: $(cat "$E")"
  R modal "$T/prev/job.json" > /dev/null 2> "$E"
  expect "$U: modal of a job.json exit" $? 0
  # a previous run beside a foreign file, a symbolic link inside, a fake marker: refused
  echo mine > "$T/prev/mine.txt"
  mine "$T/prev/mine.txt"
  before=$(snap "$T/prev")
  R run --scenario local --out "$T/prev" 2> "$E"
  expect "$U: run + foreign file exit" $? 2
  same "$U: run + foreign file untouched" "$(snap "$T/prev")" "$before"
  has "$U: run + foreign file message" "$E" "mine.txt"
  rm "$T/prev/mine.txt"
  ln -s "$T/notes" "$T/prev/signals/zz.csv"
  mine "$T/prev/signals/zz.csv"
  before=$(snap "$T/prev")
  R run --scenario local --out "$T/prev" 2> "$E"
  expect "$U: run + symlink exit" $? 2
  same "$U: run + symlink untouched" "$(snap "$T/prev")" "$before"
  has "$U: run + symlink message" "$E" "signals/zz.csv"
  rm "$T/prev/signals/zz.csv"
  cp "$T/prev/.drivetrain-run" "$T/marker.keep"
  echo "not a marker" > "$T/prev/.drivetrain-run"
  mine "$T/prev/.drivetrain-run"
  R run --scenario local --out "$T/prev" 2> /dev/null
  expect "$U: fake marker exit" $? 2
  cp "$T/marker.keep" "$T/prev/.drivetrain-run"

  # ---- an empty folder is written in place: mode, owner, group kept ------------------------
  userdir "$U" "$T/empty"
  chmod 2770 "$T/empty"
  [ $ROOT = 1 ] && [ "$U" = root ] && chown 65534:100 "$T/empty"
  st_before=$(stat -c '%a %u %g %i' "$T/empty")
  R run "$T/short.json" --out "$T/empty" --quiet 2> "$E"
  expect "$U: empty folder exit" $? 0
  expect "$U: empty folder keeps mode, owner, group, inode" "$(stat -c '%a %u %g %i' "$T/empty")" "$st_before"
  [ -f "$T/empty/job.json" ] && ok || bad "$U: empty folder: no job.json: $(cat "$E")"
  expect "$U: empty folder's files take its group" "$(stat -c %g "$T/empty/job.json")" "$(stat -c %g "$T/empty")"
  # a new folder under a setgid parent gets the parent's group and setgid bit, as mkdir gives
  userdir "$U" "$T/sgid"
  chmod 2770 "$T/sgid"
  [ $ROOT = 1 ] && [ "$U" = root ] && chgrp 100 "$T/sgid"
  R run "$T/short.json" --out "$T/sgid/new" --quiet 2> "$E"
  expect "$U: new folder under a setgid parent exit" $? 0
  expect "$U: new folder under a setgid parent: group" "$(stat -c %g "$T/sgid/new")" "$(stat -c %g "$T/sgid")"
  expect "$U: new folder under a setgid parent: setgid" "$(stat -c %A "$T/sgid/new" | cut -c7)" s
  no_debris "$U: empty folder" "$T"

  # ---- the real cause, before simulating; long names ---------------------------------------
  echo data > "$T/afile"
  R run "$T/short.json" --out "$T/afile/sub" 2> "$E"
  expect "$U: parent is a file exit" $? 2
  has "$U: parent is a file message" "$E" "is a file, not a folder"
  hasnt "$U: parent is a file: no simulation" "$E" "wrote"
  R run "$T/short.json" --out "$T/afile" 2> "$E"
  expect "$U: --out is a file exit" $? 2
  expect "$U: --out file untouched" "$(cat "$T/afile")" data
  ln -s "$T/nowhere" "$T/dangling"
  R run "$T/short.json" --out "$T/dangling" 2> "$E"
  expect "$U: dangling link exit" $? 2
  has "$U: dangling link message" "$E" "symbolic link"
  [ ! -e "$T/nowhere" ] && ok || bad "$U: a dangling link's target was made"
  userdir "$U" "$T/linked"
  ln -s "$T/linked" "$T/tolinked"
  R run "$T/short.json" --out "$T/tolinked" --quiet 2> "$E"
  expect "$U: link to an empty folder exit" $? 0
  [ -L "$T/tolinked" ] && [ -f "$T/linked/job.json" ] && ok || bad "$U: link to a folder: $(cat "$E")"
  n250=$(printf '%0250d' 0)
  n256=$(printf '%0256d' 0)
  R run "$T/short.json" --out "$T/$n250" --quiet 2> "$E"
  expect "$U: 250-byte name exit" $? 0
  [ -f "$T/$n250/job.json" ] && ok || bad "$U: 250-byte name: $(cat "$E")"
  R run "$T/short.json" --out "$T/$n256" 2> "$E"
  expect "$U: 256-byte name exit" $? 2
  has "$U: 256-byte name message" "$E" "at most 255"
  long=$T
  while [ ${#long} -lt 4199 ]; do long="$long/aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"; done
  long=$(printf '%.4199s' "$long")
  before=$(snap "$T")
  R run "$T/short.json" --out "$long" 2> "$E"
  expect "$U: 4199-byte path exit" $? 2
  has "$U: 4199-byte path message" "$E" "at most 4095"
  same "$U: 4199-byte path: no folder made" "$(snap "$T")" "$before"

  # ---- failures and signals leave nothing -----------------------------------------------
  # SIGTERM while writing a new DIR whose parents are made for it
  $AS "$DT" run "$W/long.json" --out "$T/sig/made/for/it" --quiet 2> "$E" &
  pid=$!
  if wait_glob "$T/sig/made/for" '^\.drivetrain-run-'; then
    kill -TERM $pid
    wait $pid
    expect "$U: SIGTERM exit" $? 143
    [ ! -e "$T/sig" ] && ok || bad "$U: SIGTERM left $(find "$T/sig" | head -5)"
    has "$U: SIGTERM message" "$E" "interrupted by SIGTERM"
  else
    wait $pid
    bad "$U: the write phase was never seen (SIGTERM case)"
  fi
  no_debris "$U: SIGTERM" "$T"
  # SIGINT (at its default action, which a shell's background job does not have) while
  # writing into an empty folder: emptied again, mode kept
  userdir "$U" "$T/sigint"
  chmod 700 "$T/sigint"
  $AS env --default-signal=INT "$DT" run "$W/long.json" --out "$T/sigint" --quiet 2> "$E" &
  pid=$!
  if wait_for -e "$T/sigint/spectra"; then
    kill -INT $pid
    wait $pid
    expect "$U: SIGINT exit" $? 130
    expect "$U: SIGINT: folder emptied" "$(ls -A "$T/sigint" | wc -l)" 0
    expect "$U: SIGINT: mode kept" "$(stat -c %a "$T/sigint")" 700
  else
    wait $pid
    bad "$U: the write phase was never seen (SIGINT case)"
  fi
  # SIGTERM while replacing a previous run: the previous run stays as it was
  before=$(snap "$T/prev")
  $AS "$DT" run "$W/long.json" --out "$T/prev" --quiet 2> "$E" &
  pid=$!
  if wait_glob "$T" '^\.drivetrain-run-'; then
    kill -TERM $pid
    wait $pid
    expect "$U: SIGTERM in a replace exit" $? 143
    same "$U: SIGTERM in a replace: previous run kept" "$(snap "$T/prev")" "$before"
  else
    wait $pid
    bad "$U: the write phase was never seen (replace case)"
  fi
  no_debris "$U: SIGTERM in a replace" "$T"

  # ---- plot --out ------------------------------------------------------------------------
  P="$T/prev"
  R plot "$P" dte --kind spectrum --out "$T/ref.png" 2> "$E"
  expect "$U: plot exit" $? 0
  is_png "$T/ref.png" && ok || bad "$U: plot: no PNG"
  # -o and --kind=spectrum are the same options
  R plot "$P" dte --kind=spectrum -o "$T/ref2.png" 2> "$E"
  expect "$U: plot -o --kind= exit" $? 0
  cmp -s "$T/ref.png" "$T/ref2.png" && ok || bad "$U: -o/--kind= differ from --out/--kind"
  # --out - is standard output
  R plot "$P" dte --kind spectrum --out - > "$T/stdout.png" 2> "$E"
  expect "$U: plot --out - exit" $? 0
  cmp -s "$T/ref.png" "$T/stdout.png" && ok || bad "$U: --out - differs"
  # a symbolic link: the link stays, its target is written
  echo old > "$T/target.png"
  ln -s target.png "$T/link.png"
  mine "$T/target.png" "$T/link.png"
  R plot "$P" dte --kind spectrum --out "$T/link.png" 2> "$E"
  expect "$U: plot into a link exit" $? 0
  [ -L "$T/link.png" ] && ok || bad "$U: the link was replaced"
  cmp -s "$T/ref.png" "$T/target.png" && ok || bad "$U: the link's target was not written"
  # a hard link: both names stay one file
  echo old > "$T/hard1.png"
  ln "$T/hard1.png" "$T/hard2.png"
  mine "$T/hard1.png"
  R plot "$P" dte --kind spectrum --out "$T/hard1.png" 2> "$E"
  expect "$U: plot into a hard link exit" $? 0
  expect "$U: hard link kept" "$(stat -c %i "$T/hard1.png")" "$(stat -c %i "$T/hard2.png")"
  cmp -s "$T/ref.png" "$T/hard2.png" && ok || bad "$U: the other name does not see the PNG"
  # a plain file is replaced with its mode
  echo old > "$T/plain.png"
  chmod 640 "$T/plain.png"
  [ "$U" = nobody ] && chown 65534:65534 "$T/plain.png"
  R plot "$P" dte --kind spectrum --out "$T/plain.png" 2> "$E"
  expect "$U: plot over a file exit" $? 0
  expect "$U: plot over a file keeps its mode" "$(stat -c %a "$T/plain.png")" 640
  cmp -s "$T/ref.png" "$T/plain.png" && ok || bad "$U: plain file not written"
  # a folder, a dangling link: refused, untouched
  mkdir "$T/afolder.png"
  R plot "$P" dte --out "$T/afolder.png" 2> "$E"
  expect "$U: plot into a folder exit" $? 2
  [ -d "$T/afolder.png" ] && [ -z "$(ls -A "$T/afolder.png")" ] && ok || bad "$U: folder touched"
  ln -s "$T/missing.png" "$T/dangling.png"
  R plot "$P" dte --out "$T/dangling.png" 2> "$E"
  expect "$U: plot into a dangling link exit" $? 2
  [ ! -e "$T/missing.png" ] && [ -L "$T/dangling.png" ] && ok || bad "$U: dangling link followed"
  no_debris "$U: plots" "$T"
  # plot reads its own formats with a real parser: re-spaced JSON, CRLF CSV
  cp -r "$P" "$T/respaced"
  sed 's/,/, /g; s/:/ : /g; s/\[/[\n  /g' "$P/spectra/dte.json" > "$T/respaced/spectra/dte.json"
  sed 's/$/\r/' "$P/signals/dte.csv" > "$T/respaced/signals/dte.csv"
  mine "$T/respaced"
  R plot "$T/respaced" dte --kind spectrum --out "$T/re.png" 2> "$E"
  expect "$U: plot of a re-spaced spectrum exit" $? 0
  cmp -s "$T/ref.png" "$T/re.png" && ok || bad "$U: re-spaced spectrum plots otherwise: $(cat "$E")"
  R plot "$P" dte --out "$T/time1.png" 2> /dev/null
  R plot "$T/respaced" dte --out "$T/time2.png" 2> "$E"
  expect "$U: plot of a CRLF CSV exit" $? 0
  cmp -s "$T/time1.png" "$T/time2.png" && ok || bad "$U: CRLF CSV plots otherwise: $(cat "$E")"
  # messages name the folder; the hint points at a list that exists
  R plot "$P" dte --from 5 --to 6 --out "$T/x.png" 2> "$E"
  expect "$U: plot empty range exit" $? 2
  has "$U: plot message names the folder" "$E" "run folder $P"
  R plot "$P" DTE --out "$T/x.png" 2> "$E"
  expect "$U: plot unknown signal exit" $? 2
  has "$U: plot hint" "$E" "drivetrain plot --help lists them"
  [ ! -e "$T/x.png" ] && ok || bad "$U: a failed plot wrote its file"
done

# ---- as the unprivileged user only: permissions -------------------------------------------
if echo " $USERS " | grep -q ' nobody '; then
  T="$W/nobody"
  # an empty folder of the user's under a parent they may not write: written in place
  mkdir -p "$W/rootonly/hers"
  chown 65534:65534 "$W/rootonly/hers"
  as nobody "$DT" run "$W/short.json" --out "$W/rootonly/hers" --quiet 2> "$T/err"
  expect "nobody: empty folder under a root parent exit" $? 0
  [ -f "$W/rootonly/hers/job.json" ] && ok || bad "nobody: folder under root parent: $(cat "$T/err")"
  # a previous run there is replaced in place (its folder cannot be renamed)
  as nobody "$DT" run --scenario healthy --out "$W/rootonly/hers" --quiet 2> "$T/err"
  expect "nobody: replace in place exit" $? 0
  grep -q '"scenario":	"healthy"' "$W/rootonly/hers/job.json" && ok || bad "nobody: not replaced in place"
  no_debris "nobody: replace in place" "$W/rootonly"
  # an unreadable parent: said before simulating
  mkdir -p "$W/locked/inner"
  chmod 700 "$W/locked"
  as nobody "$DT" run "$W/short.json" --out "$W/locked/inner/out" 2> "$T/err"
  expect "nobody: unreadable parent exit" $? 2
  has "nobody: unreadable parent message" "$T/err" "cannot look into $W/locked"
  as nobody "$DT" run "$W/short.json" --out "$W/rootonly/new" 2> "$T/err"
  expect "nobody: unwritable parent exit" $? 2
  has "nobody: unwritable parent message" "$T/err" "cannot create folders in $W/rootonly"
  # a previous run with a read-only subfolder: refused up front, untouched
  chmod 555 "$T/prev/signals"
  before=$(snap "$T/prev")
  as nobody "$DT" run --scenario local --out "$T/prev" 2> "$T/err"
  expect "nobody: read-only signals/ exit" $? 2
  same "nobody: read-only signals/ untouched" "$(snap "$T/prev")" "$before"
  has "nobody: read-only signals/ message" "$T/err" "$T/prev/signals"
  chmod 755 "$T/prev/signals"
  no_debris "nobody: read-only signals/" "$T"
  # plot: a file of root's (0666) in the user's folder is written in place, owner kept
  echo old > "$T/roots.png"
  chmod 666 "$T/roots.png"
  as nobody "$DT" plot "$T/prev" dte --out "$T/roots.png" 2> "$T/err"
  expect "nobody: plot into root's file exit" $? 0
  expect "nobody: root's file keeps its owner" "$(stat -c '%u %a' "$T/roots.png")" "0 666"
  is_png "$T/roots.png" && ok || bad "nobody: root's file not written"
  # a read-only file: refused; a folder they cannot write: refused before rendering
  echo old > "$T/ro.png"
  chown 65534:65534 "$T/ro.png"
  chmod 444 "$T/ro.png"
  as nobody "$DT" plot "$T/prev" dte --out "$T/ro.png" 2> "$T/err"
  expect "nobody: plot into a read-only file exit" $? 2
  expect "nobody: read-only file untouched" "$(cat "$T/ro.png")" old
  as nobody "$DT" plot "$T/prev" dte --out "$W/rootonly/p.png" 2> "$T/err"
  expect "nobody: plot into a root folder exit" $? 2
  has "nobody: plot into a root folder message" "$T/err" "$W/rootonly"
fi

# ---- as root, in a private mount namespace: devices, mount points, a full disk ------------
if [ $ROOT = 1 ]; then
  if unshare -m --propagation private true 2> /dev/null; then
    cat > "$W/ns.sh" <<'NS'
set -u
W=$1; DT=$2; JC=$3
fails=0; checks=0
ok() { checks=$((checks + 1)); }
bad() { checks=$((checks + 1)); fails=$((fails + 1)); echo "test_cli_safety: FAIL: $*" >&2; }
expect() { if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi; }
debris() { ls -a "$1" | grep -E '^\.drivetrain-(run|plot)-|\.tmp-|\.old-' || true; }
P="$W/root/prev"
# a private /dev: the machine's own is never touched
mount -t tmpfs -o mode=755 tmpfs /dev || { echo "ns: cannot mount a tmpfs on /dev"; exit 3; }
mknod -m 666 /dev/null c 1 3 && mknod -m 666 /dev/full c 1 7 && ln -s /proc/self/fd/1 /dev/stdout
"$DT" plot "$P" dte --out /dev/null 2> "$W/nserr"
expect "plot --out /dev/null exit" $? 0
expect "/dev/null is still the device" "$(stat -c '%F %t:%T' /dev/null)" "character special file 1:3"
expect "no temporary in /dev" "$(debris /dev)" ""
"$DT" plot "$P" dte --out /dev/stdout > "$W/viastdout.png" 2> "$W/nserr"
expect "plot --out /dev/stdout exit" $? 0
[ -L /dev/stdout ] && ok || bad "/dev/stdout is no longer a link"
cmp -s "$W/viastdout.png" "$W/root/time1.png" && ok || bad "/dev/stdout did not get the PNG"
"$DT" plot "$P" dte --out /dev/full 2> "$W/nserr"
expect "plot --out /dev/full exit" $? 1
grep -q "cannot write /dev/full" "$W/nserr" && ok || bad "/dev/full message: $(cat "$W/nserr")"
expect "/dev/full is still the device" "$(stat -c '%F %t:%T' /dev/full)" "character special file 1:7"
# write errors on standard output
for c in "params" "modal" "modal --json" "run --help"; do
  # shellcheck disable=SC2086
  "$DT" $c > /dev/full 2> "$W/nserr"
  expect "$c > /dev/full exit" $? 1
  grep -q "cannot write standard output" "$W/nserr" && ok || bad "$c > /dev/full: $(cat "$W/nserr")"
done
# an empty mount point (docker -v): written in place, then replaced in place
mkdir -p "$W/mnt"
mount -t tmpfs -o mode=2775 tmpfs "$W/mnt"
"$DT" run --scenario local --out "$W/mnt" --quiet 2> "$W/nserr"
expect "empty mount point exit" $? 0
[ -f "$W/mnt/job.json" ] && ok || bad "mount point: $(cat "$W/nserr")"
expect "mount point mode kept" "$(stat -c %a "$W/mnt")" 2775
"$DT" run --scenario healthy --out "$W/mnt" --quiet 2> "$W/nserr"
expect "previous run at a mount point exit" $? 0
grep -q '"scenario":	"healthy"' "$W/mnt/job.json" && ok || bad "mount point not replaced"
expect "mount point: no debris" "$(debris "$W/mnt")" ""
umount "$W/mnt"
# a full disk: a new DIR (and the parents made for it) leaves nothing; a previous run stays
mount -t tmpfs -o size=400k tmpfs "$W/mnt"
"$DT" run --scenario local --out "$W/mnt/made/for/it" --quiet 2> "$W/nserr"
expect "full disk exit" $? 1
expect "full disk leaves nothing" "$(ls -A "$W/mnt")" ""
grep -q "No space left" "$W/nserr" && ok || bad "full disk message: $(cat "$W/nserr")"
grep -q "drivetrain-run-" "$W/nserr" && bad "full disk message names a temporary: $(cat "$W/nserr")" || ok
umount "$W/mnt"
size=$(du -sk "$W/root/empty" | cut -f1) # a run of short.json: room for it and half another
mount -t tmpfs -o size=$((size * 3 / 2))k tmpfs "$W/mnt"
"$DT" run "$W/short.json" --out "$W/mnt/run" --quiet 2> "$W/nserr"
expect "full disk, first run exit" $? 0
before=$(cd "$W/mnt/run" && find . -type f -exec sha256sum {} + | sort)
"$DT" run "$W/short.json" --out "$W/mnt/run" --quiet 2> "$W/nserr"
expect "full disk, replace exit" $? 1
expect "full disk, replace: previous run kept" "$(cd "$W/mnt/run" && find . -type f -exec sha256sum {} + | sort)" "$before"
expect "full disk, replace: no debris" "$(debris "$W/mnt")" ""
# an empty folder on a full disk is emptied again
umount "$W/mnt"
mount -t tmpfs -o size=200k tmpfs "$W/mnt"
mkdir "$W/mnt/e"
"$DT" run --scenario local --out "$W/mnt/e" --quiet 2> "$W/nserr"
expect "full disk, empty folder exit" $? 1
expect "full disk, empty folder emptied" "$(ls -A "$W/mnt/e")" ""
umount "$W/mnt"
echo "ns: $checks checks, $fails failed"
[ $fails -eq 0 ]
NS
    unshare -m --propagation private sh "$W/ns.sh" "$W" "$DT" "$JC" > "$W/ns.out" 2>&1
    rc=$?
    cat "$W/ns.out" | grep -v '^ns: ' >&2
    n=$(sed -n 's/^ns: \([0-9]*\) checks, \([0-9]*\) failed$/\1 \2/p' "$W/ns.out")
    if [ -n "$n" ]; then
      checks=$((checks + ${n% *}))
      fails=$((fails + ${n#* }))
    else
      bad "namespace part did not finish: rc $rc: $(tail -n 5 "$W/ns.out")"
    fi
  else
    skip "unshare -m is not allowed here (the kernel refuses a mount namespace): device, mount point and full-disk cases not run"
  fi
fi

# ---- validation: one path, strict JSON, bounded input, warnings, options ----------------------
T="$W/v"
mkdir -p "$T"
echo '{"scenario":"healthy","params":{"defects":{"local":1e309}}}' > "$T/inf.json"
"$DT" run "$T/inf.json" --scenario local --out "$T/o" 2> "$T/err"
expect "--scenario with local 1e309 exit" $? 2
grep -q 'params.defects.local' "$T/err" && ok || bad "1e309 not named: $(cat "$T/err")"
"$DT" run "$T/inf.json" --out "$T/o" 2> /dev/null
expect "local 1e309 exit" $? 2
printf '{"params":{"engine":{"speed_rpm":\0131200}}}' > "$T/vt.json"
"$DT" run "$T/vt.json" --out "$T/o" 2> "$T/err"
expect "VT between tokens exit" $? 2
grep -q 'params.engine.speed_rpm: malformed JSON at byte 33' "$T/err" && ok || bad "VT: $(cat "$T/err")"
echo '{"params":{"engine":{"speed_rpm":01200}}}' | "$DT" run - --out "$T/o" 2> "$T/err"
expect "01200 exit" $? 2
grep -q 'params.engine.speed_rpm:.*leading zero' "$T/err" && ok || bad "01200: $(cat "$T/err")"
echo '{"params":{"engine":{"speed_rpm":1200.}}}' | "$DT" modal - 2> "$T/err" > /dev/null
expect "1200. exit" $? 2
echo '{"label":"a\u0000b"}' | "$DT" run - --out "$T/o" 2> "$T/err"
expect "\\u0000 exit" $? 2
grep -q '^  label: ' "$T/err" && ok || bad "\\u0000: $(cat "$T/err")"
[ ! -e "$T/o" ] && ok || bad "an invalid job wrote its folder"
"$DT" run /dev/zero --out "$T/o" 2> "$T/err"
expect "/dev/zero exit" $? 2
grep -q 'larger than 1048576 bytes' "$T/err" && ok || bad "/dev/zero: $(cat "$T/err")"
head -c 1048577 /dev/zero | tr '\0' ' ' | "$DT" modal - 2> "$T/err" > /dev/null
expect "1 MiB + 1 on stdin exit" $? 2
grep -q 'standard input is larger than 1048576' "$T/err" && ok || bad "stdin limit: $(cat "$T/err")"
{ printf '{}'; head -c 1048574 /dev/zero | tr '\0' ' '; } | "$DT" modal - > /dev/null 2> "$T/err"
expect "exactly 1 MiB on stdin exit" $? 0
"$DT" run --scenario local --threads 2x --out "$T/o" 2> "$T/err"
expect "--threads 2x exit" $? 2
grep -q "threads must be a whole number" "$T/err" && ok || bad "--threads 2x: $(cat "$T/err")"
"$DT" run "$W/short.json" --threads=1 -o "$T/t1" --quiet 2> "$T/err"
expect "--threads=1 -o exit" $? 0
echo '{"params":{"engine":{"Tp":5000}}}' | "$DT" modal - 2> "$T/err" > /dev/null
expect "clutch exit" $? 2
grep -q 'Tp = 5000 N\*m is more than the' "$T/err" && ok || bad "clutch message: $(cat "$T/err")"
# aliasing: 10 000 rpm, 30 teeth: fm = 5 kHz; at 20 kHz 2fm = Nyquist and 3fm folds (the
# point-sampled record, output.anti_alias false: the warning of before the measurement chain;
# test_cli.sh has the anti-aliased one)
echo '{"params":{"engine":{"speed_rpm":10000,"Tp":300}},"output":{"duration":0.13,"discard":0.1,"anti_alias":false}}' > "$T/fast.json"
"$DT" run "$T/fast.json" --out "$T/fast" --quiet 2> "$T/err"
expect "aliasing job exit" $? 0
grep -q 'warning: aliasing: 2fm = 10000 Hz, 3fm = 15000 Hz are at or above the Nyquist frequency 10000 Hz' "$T/err" &&
  ok || bad "aliasing warning: $(cat "$T/err")"
grep -q 'output.sample_rate 31000 Hz or more' "$T/err" && ok || bad "aliasing: no rate named"
expect "aliasing: summary.warnings" "$(grep -c 'aliasing: 2fm' "$T/fast/job.json")" 1
grep -q '"warnings":	\[\]' "$W/root/prev/job.json" && ok || bad "a job without aliasing has warnings"
# help lists the signals
"$DT" run --help > "$T/help"
grep -qw 'dte' "$T/help" && grep -qw 'theta12_ddot' "$T/help" && ok || bad "run --help lists no signals"
"$DT" plot --help > "$T/help"
grep -qw 'dte' "$T/help" && ok || bad "plot --help lists no signals"

echo "test_cli_safety: $checks checks, $fails failed, $skips skipped"
[ $fails -eq 0 ]
