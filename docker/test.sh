#!/bin/sh
# The container test, part of the test command (scripts/test.sh). It builds the image and
# runs it the way docker/compose.yml describes, then checks it from the host through the
# port published on 127.0.0.1 only:
#  - docker/compose.yml parses, and what it names (image, port, volume, secret, grace) agrees
#    with the image (EXPOSE, VOLUME, DRIVETRAIN_LISTEN/DB) and with the variables it documents;
#  - the health status reaches `healthy`; the server's process is not root;
#  - the whole black-box API suite (tests/server/test_server with BASE_URL, TOKEN and a
#    SERVER_RESTART that kill -9s the container and starts it again: no accepted job lost);
#  - `docker stop` with a job running exits 0 (within the grace: no SIGKILL) and says
#    "stopped"; a NEW container on the same volume (an upgrade) serves every earlier job and
#    result unchanged and finishes the interrupted job;
#  - a container whose token file is missing or unreadable, or whose volume is unwritable
#    (root-owned, or read-only with a database in it), exits non-zero saying which and why;
#  - the cluster, docker/compose.cluster.yml: PostgreSQL (its image built from the same base
#    with Debian's postgresql-15, docker/postgres/) and two nodes of the image above on the
#    project's network. The file parses and names what the test expects (ports on 127.0.0.1
#    only, no password in a URL, the same service image); PostgreSQL initdb's its volume and
#    does not run as root; /v1/nodes shows both nodes; the whole API suite against node1
#    while node2 takes jobs too (SERVER_RESTART kill -9s node1 and starts it again) and
#    node2 ran some of them; a study with node2 SIGKILLed in the middle: every job of it
#    succeeds, those node2 held are claimed once more and the rest once (the store's
#    attempts, read with psql in the postgres container), and /v1/nodes then shows node2
#    not alive.
#
# What it needs, and gets where it can (as root, Debian's apt): the docker.io package and a
# running engine (dockerd is started in the background if none answers, no systemd, and
# stopped at the end); a Debian 12 base image. Without a registry, the base is made locally,
# once per machine: debootstrap --variant=minbase bookworm from the mirror apt already uses,
# imported as drivetrain-base:bookworm and reused by later runs. DEBIAN_IMAGE=debian:12-slim
# (or any Debian 12 image) uses that instead. Compose v2 (`docker compose`) runs the
# container where it is installed; elsewhere (Debian 12 packages only compose 1.29) plain
# `docker run` does, with the arguments docker/testlib.py derives from compose.yml.
#
# Exit status: 0 passed; 1 failed; 77 not run because no Docker engine can be started on this
# machine (the reason is printed). Only one run at a time per machine (a lock in /tmp).
# Variables: DRIVETRAIN_PORT (18080), the host port on 127.0.0.1 (the cluster's nodes: the
# next two); DRIVETRAIN_WORKERS (2, also per node); DRIVETRAIN_CLUSTER_LEASE (5: the nodes'
# lease in seconds, short so that node2's jobs come back soon);
# DRIVETRAIN_GRACE (2: the server's grace on stop, kept short here); DEBIAN_IMAGE (above);
# DOCKER_BUILDKIT (0: the legacy builder, which needs nothing from a registry).
# Everything it creates is removed at the end, whatever happens, except the base and the
# images (the service's, PostgreSQL's) and the build cache, so a second run skips
# debootstrap and builds from cache.
set -eu
cd "$(dirname "$0")/.."
top=$(pwd)
PORT=${DRIVETRAIN_PORT:-18080}
WORKERS=${DRIVETRAIN_WORKERS:-2}
GRACE=${DRIVETRAIN_GRACE:-2}
BASE_TAG=drivetrain-base:bookworm
project=drivetrain-test
cproject=drivetrain-test-cluster    # docker/compose.cluster.yml's
label=drivetrain.test=1             # on every container and volume this script creates
T0=$(date +%s.%N)

say() { echo "== docker/test.sh: $*"; }
not_run() { echo "docker/test.sh: $*: container test not run (77)"; exit 77; }
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
status=0
fail() { echo "FAIL: $*"; status=1; }
timings=""
timing() { timings="$timings
   $1: $2"; }

# Packages from Debian's archive, installed only when missing.
apt_install() {
  missing=""
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing="$missing $p"
  done
  [ -n "$missing" ] || return 0
  [ "$(id -u)" = 0 ] || { echo "docker/test.sh: need$missing (run as root to install)"; return 1; }
  say "apt-get install$missing"
  export DEBIAN_FRONTEND=noninteractive
  ta=$(date +%s.%N)
  # shellcheck disable=SC2086
  apt-get install -y -qq --no-install-recommends $missing >/dev/null 2>&1 ||
    { apt-get update -qq && apt-get install -y -qq --no-install-recommends $missing >/dev/null; }
  timing "apt-get install$missing" "$(since "$ta") s"
}

# One run at a time: they would share the port, the names and the engine.
exec 9>/tmp/drivetrain-docker-test.lock
if ! flock -n 9; then say "waiting for another docker/test.sh to finish"; flock 9; fi

work=$(mktemp -d /tmp/dt-docker-test-XXXXXX)
dockerd_pid=""
dockerd_pidfile=/run/drivetrain-test-dockerd.pid   # a dockerd this script started
compose_v2=0
remove_ours() {
  if [ "$compose_v2" = 1 ]; then
    docker compose -p "$project" -f "$top/docker/compose.yml" down -v --remove-orphans \
      >/dev/null 2>&1 || true
    docker compose -p "$cproject" -f "$top/docker/compose.cluster.yml" down -v --remove-orphans \
      >/dev/null 2>&1 || true
  fi
  # -v: also the anonymous volumes (the nodes' /var/lib/drivetrain)
  ids=$(docker ps -aq --filter "label=$label" 2>/dev/null) || ids=""
  # shellcheck disable=SC2086
  [ -z "$ids" ] || docker rm -f -v $ids >/dev/null 2>&1 || true
  ids=$(docker volume ls -q --filter "label=$label" 2>/dev/null) || ids=""
  # shellcheck disable=SC2086
  [ -z "$ids" ] || docker volume rm -f $ids >/dev/null 2>&1 || true
  ids=$(docker network ls -q --filter "label=$label" 2>/dev/null) || ids=""
  # shellcheck disable=SC2086
  [ -z "$ids" ] || docker network rm $ids >/dev/null 2>&1 || true
}
cleanup() {
  rc=$?
  trap - EXIT INT TERM HUP
  if [ -n "$dockerd_pid" ] || docker info >/dev/null 2>&1; then remove_ours; fi
  if [ -n "$dockerd_pid" ]; then
    kill -TERM "$dockerd_pid" 2>/dev/null || true
    i=0
    while kill -0 "$dockerd_pid" 2>/dev/null && [ $i -lt 300 ]; do i=$((i + 1)); sleep 0.1; done
    kill -KILL "$dockerd_pid" 2>/dev/null || true
    rm -f "$dockerd_pidfile"
  fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
trap 'exit 129' HUP

# ---- the engine --------------------------------------------------------------------------
if ! command -v dockerd >/dev/null 2>&1 || ! command -v docker >/dev/null 2>&1; then
  if ! docker info >/dev/null 2>&1; then
    apt_install docker.io || not_run "no Docker engine, and the docker.io package could not be installed"
  fi
fi
if [ -s "$dockerd_pidfile" ] && [ "$(cat "/proc/$(cat "$dockerd_pidfile")/comm" 2>/dev/null)" = dockerd ]; then
  dockerd_pid=$(cat "$dockerd_pidfile")        # left by an interrupted run: stop it at the end
fi
if ! docker info >/dev/null 2>&1; then
  [ "$(id -u)" = 0 ] || not_run "no Docker engine answers, and only root can start dockerd"
  # A dockerd that is still stopping (it stops answering before it removes its pid file).
  old=$(cat /var/run/docker.pid 2>/dev/null) || old=""
  i=0
  while [ -n "$old" ] && kill -0 "$old" 2>/dev/null && ! docker info >/dev/null 2>&1; do
    i=$((i + 1))
    [ $i -lt 300 ] || not_run "dockerd (pid $old) runs but does not answer 'docker info'"
    sleep 0.1
  done
fi
if ! docker info >/dev/null 2>&1; then
  say "starting dockerd in the background (no engine answered)"
  t=$(date +%s.%N)
  setsid dockerd >"$work/dockerd.log" 2>&1 &
  dockerd_pid=$!
  echo "$dockerd_pid" >"$dockerd_pidfile"
  i=0
  until docker info >/dev/null 2>&1; do
    i=$((i + 1))
    if ! kill -0 "$dockerd_pid" 2>/dev/null || [ $i -gt 600 ]; then
      tail -n 15 "$work/dockerd.log"
      kill -KILL "$dockerd_pid" 2>/dev/null || true
      dockerd_pid=""
      rm -f "$dockerd_pidfile"
      not_run "dockerd did not start ($(tail -n 1 "$work/dockerd.log" | cut -c1-200))"
    fi
    sleep 0.1
  done
  timing "dockerd start" "$(since "$t") s"
fi
if docker compose version >/dev/null 2>&1; then compose_v2=1; fi
remove_ours                       # whatever an interrupted run left behind
echo "   engine $(docker version -f '{{.Server.Version}}'), client $(docker version -f '{{.Client.Version}}'), $([ $compose_v2 = 1 ] && echo "compose v2" || echo "no compose v2: plain docker run")"

# ---- docker/compose.yml ------------------------------------------------------------------
PY=python3
if ! python3 -c 'import yaml' 2>/dev/null; then
  apt_install python3-yaml || { echo "FAIL: python3-yaml (to read docker/compose.yml) is missing"; exit 1; }
  PY=/usr/bin/python3
fi
od -An -tx1 -N24 /dev/urandom | tr -d ' \n' >"$work/token"
chmod 0644 "$work/token"          # the container's user (uid 10001) reads the secret
TOKEN=$(cat "$work/token")
say "docker/compose.yml"
mkdir "$work/defaults"            # first as a user gets it: none of its variables set
env -u DRIVETRAIN_PORT -u DRIVETRAIN_TOKEN_SECRET -u DRIVETRAIN_WORKERS -u DRIVETRAIN_GRACE \
  "$PY" docker/testlib.py compose docker/compose.yml drivetrain drivetrain "$work/defaults"
export DRIVETRAIN_TOKEN_SECRET="$work/token" DRIVETRAIN_PORT="$PORT" \
       DRIVETRAIN_WORKERS="$WORKERS" DRIVETRAIN_GRACE="$GRACE"
"$PY" docker/testlib.py compose docker/compose.yml "$project" drivetrain "$work"
(
  # shellcheck disable=SC1091
  . "$work/defaults/compose.env"
  bad=0
  [ "$C_HOST_IP:$C_HOST_PORT" = 127.0.0.1:8080 ] || { echo "FAIL: default port $C_HOST_IP:$C_HOST_PORT, not 127.0.0.1:8080"; bad=1; }
  [ "$C_SECRET_FILE" = "$top/docker/secrets/drivetrain_token" ] || { echo "FAIL: default secret $C_SECRET_FILE"; bad=1; }
  [ "$C_STOP_GRACE" -gt "$C_ENV_DRIVETRAIN_GRACE" ] ||
    { echo "FAIL: stop_grace_period ${C_STOP_GRACE}s does not exceed DRIVETRAIN_GRACE ${C_ENV_DRIVETRAIN_GRACE}s"; bad=1; }
  exit $bad
) || status=1
# shellcheck disable=SC1091
. "$work/compose.env"
[ "$C_HOST_IP" = 127.0.0.1 ] || fail "compose.yml publishes on $C_HOST_IP, not 127.0.0.1 only"
[ "$C_HOST_PORT" = "$PORT" ] || fail "compose.yml's port ignores DRIVETRAIN_PORT ($C_HOST_PORT)"
[ "$C_SECRET_FILE" = "$work/token" ] || fail "compose.yml's secret ignores DRIVETRAIN_TOKEN_SECRET"
[ "$C_ENV_DRIVETRAIN_TOKEN_FILE" = "$C_SECRET_TARGET" ] ||
  fail "DRIVETRAIN_TOKEN_FILE=$C_ENV_DRIVETRAIN_TOKEN_FILE is not the secret's path $C_SECRET_TARGET"
[ "$C_DOCKERFILE" = "$top/docker/Dockerfile" ] || fail "compose.yml builds $C_DOCKERFILE"
echo "   image $C_IMAGE, 127.0.0.1:$C_HOST_PORT -> $C_PORT, volume $C_VOLUME_KEY -> $C_VOLUME_TARGET, secret $C_SECRET -> $C_SECRET_TARGET, grace ${C_STOP_GRACE}s"
cname="$project-$C_SERVICE-1"     # compose v2's name for the service's container
compose() { docker compose -p "$project" -f "$top/docker/compose.yml" "$@"; }

# ---- the base and the image -------------------------------------------------------------
# The mirror apt already uses (the first bookworm source; one-line and deb822 formats), and
# its security source if it has one.
apt_sources() {
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [ -f "$f" ] && sed -e 's/#.*//' -e 's/\[[^]]*\]//' "$f" | awk '$1 == "deb" { print $2, $3 }'
  done
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] && awk 'BEGIN { RS = ""; FS = "\n" }
      { t = u = s = ""; on = 1
        for (i = 1; i <= NF; i++) {
          l = $i; sub(/#.*/, "", l)
          if (l ~ /^Types:/) t = l
          if (l ~ /^URIs:/) { sub(/^URIs:[ \t]*/, "", l); u = l }
          if (l ~ /^Suites:/) { sub(/^Suites:[ \t]*/, "", l); s = l }
          if (l ~ /^Enabled:[ \t]*no/) on = 0
        }
        if (on && t ~ /[ \t]deb([ \t]|$)/) {
          nu = split(u, us, /[ \t]+/); ns = split(s, ss, /[ \t]+/)
          for (a = 1; a <= nu; a++) for (b = 1; b <= ns; b++) if (us[a] != "" && ss[b] != "") print us[a], ss[b]
        } }' "$f"
  done
}
make_base() {
  apt_install debootstrap || { echo "FAIL: debootstrap is missing"; exit 1; }
  mirror=$(apt_sources | awk '$2 == "bookworm" { print $1; exit }')
  security=$(apt_sources | awk '$2 == "bookworm-security" { print $1; exit }')
  : "${mirror:=http://deb.debian.org/debian}"
  say "base $BASE_TAG: debootstrap --variant=minbase bookworm from $mirror"
  t=$(date +%s.%N)
  root="$work/rootfs"
  if ! debootstrap --variant=minbase bookworm "$root" "$mirror" >"$work/debootstrap.log" 2>&1; then
    tail -n 20 "$work/debootstrap.log"; echo "FAIL: debootstrap"; exit 1
  fi
  # As Debian's own slim images: no docs, man pages or translations, no package cache.
  cat >"$root/etc/dpkg/dpkg.cfg.d/docker-slim" <<'EOS'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/groff/*
path-exclude /usr/share/info/*
path-exclude /usr/share/linda/*
path-exclude /usr/share/lintian/overrides/*
path-exclude /usr/share/locale/*
path-include /usr/share/locale/locale.alias
path-exclude /usr/share/man/*
EOS
  echo 'Acquire::Languages "none";' >"$root/etc/apt/apt.conf.d/docker-no-languages"
  # The host's apt settings for this archive (snapshot mirrors: no Valid-Until check).
  apt-config dump 2>/dev/null | grep -E '^Acquire::(Check-Valid-Until|Check-Date|https?::Proxy) ' \
    >"$root/etc/apt/apt.conf.d/90host" || true
  find "$root/usr/share/doc" -mindepth 2 ! -name copyright ! -type d -delete 2>/dev/null || true
  rm -rf "$root/usr/share/man/"* "$root/usr/share/info/"* "$root/usr/share/groff/"* \
         "$root/var/cache/apt/archives/"*.deb "$root/var/cache/apt/"*.bin "$root/var/lib/apt/lists/"* \
         "$root/var/log/"*.log "$root/etc/resolv.conf"
  find "$root/usr/share/locale" -mindepth 1 -maxdepth 1 ! -name locale.alias -exec rm -rf {} + 2>/dev/null || true
  {
    echo "deb $mirror bookworm main"
    echo "deb $mirror bookworm-updates main"
    [ -z "$security" ] || echo "deb $security bookworm-security main"
  } >"$root/etc/apt/sources.list"
  tar -C "$root" -c . | docker import -c 'CMD ["bash"]' -m "debootstrap --variant=minbase bookworm $mirror" - "$BASE_TAG" >/dev/null
  rm -rf "$root"
  timing "base (debootstrap + import)" "$(since "$t") s"
}
if [ -n "${DEBIAN_IMAGE:-}" ]; then
  base=$DEBIAN_IMAGE
  timing "base" "$base (DEBIAN_IMAGE)"
elif docker image inspect "$BASE_TAG" >/dev/null 2>&1; then
  base=$BASE_TAG
  timing "base" "$BASE_TAG reused (made $(docker image inspect -f '{{.Created}}' "$BASE_TAG" | cut -c1-16))"
else
  make_base
  base=$BASE_TAG
fi

say "image $C_IMAGE (docker build on $base)"
# The build stage is tagged too (BUILD_TAG), so that the images a new build replaces can be
# removed: on a machine that runs this often, old ones would pile up. Their layers that the
# new build reuses (the packages) stay.
BUILD_TAG=drivetrain-build:cache
old_ids=$(docker image inspect -f '{{.Id}}' "$C_IMAGE" "$BUILD_TAG" 2>/dev/null) || true
t=$(date +%s.%N)
for target in "build-stage --target build -t $BUILD_TAG" "build -t $C_IMAGE"; do
  log="$work/${target%% *}.log"
  # shellcheck disable=SC2086
  if ! DOCKER_BUILDKIT=${DOCKER_BUILDKIT:-0} docker build --build-arg DEBIAN_IMAGE="$base" \
         -f "$C_DOCKERFILE" ${target#* } "$C_CONTEXT" >"$log" 2>&1; then
    tail -n 40 "$log"; echo "FAIL: docker build"; exit 1
  fi
done
new_ids=$(docker image inspect -f '{{.Id}}' "$C_IMAGE" "$BUILD_TAG")
for id in $old_ids; do
  case $new_ids in *"$id"*) ;; *) docker rmi "$id" >/dev/null 2>&1 || true ;; esac
done
ran=$(cat "$work/build-stage.log" "$work/build.log" | grep -c -e '---> Running in' || true)
size=$(docker image inspect -f '{{.Size}}' "$C_IMAGE")
timing "image build" "$(since "$t") s ($ran steps run, the rest from cache), $((size / 1000000)) MB"
echo "   $((size / 1000000)) MB, $ran steps run, the rest from cache"
# The compose file and the image agree on the port, the volume and the database's place.
expose=$(docker image inspect -f '{{range $p, $v := .Config.ExposedPorts}}{{$p}} {{end}}' "$C_IMAGE")
vols=$(docker image inspect -f '{{range $p, $v := .Config.Volumes}}{{$p}} {{end}}' "$C_IMAGE")
ienv=$(docker image inspect -f '{{range .Config.Env}}{{println .}}{{end}}' "$C_IMAGE")
case " $expose" in *" $C_PORT/tcp "*) ;; *) fail "the image exposes $expose, compose.yml publishes $C_PORT" ;; esac
case " $vols" in *" $C_VOLUME_TARGET "*) ;; *) fail "the image's volumes are $vols, compose.yml mounts $C_VOLUME_TARGET" ;; esac
echo "$ienv" | grep -qx "DRIVETRAIN_LISTEN=.*:$C_PORT" || fail "the image's DRIVETRAIN_LISTEN is not port $C_PORT"
echo "$ienv" | grep -qx "DRIVETRAIN_DB=$C_VOLUME_TARGET/.*" || fail "the image's DRIVETRAIN_DB is not on $C_VOLUME_TARGET"

# ---- the native test client --------------------------------------------------------------
# A Release build of the same sources, like the image, so the suite's byte-for-byte
# comparisons with `drivetrain run` compare like with like. Executables in one known folder
# whatever the source layout.
say "native test client (build/docker-native, Release)"
t=$(date +%s.%N)
nbin="$top/build/docker-native/bin"
cmake -S . -B build/docker-native -DCMAKE_BUILD_TYPE=Release -DCMAKE_RUNTIME_OUTPUT_DIRECTORY="$nbin" >/dev/null
cmake --build build/docker-native -j "$(nproc)" --target drivetrain test_server >/dev/null
[ -x "$nbin/drivetrain" ] && [ -x "$nbin/test_server" ] || { echo "FAIL: no $nbin/drivetrain or test_server"; exit 1; }
timing "native client build" "$(since "$t") s"

# ---- the container -----------------------------------------------------------------------
URL="http://127.0.0.1:$PORT"
up() {   # creates and starts the service's container on the volume
  if [ "$compose_v2" = 1 ]; then
    compose up -d --no-build "$@" >/dev/null
  else
    docker volume inspect "$C_VOLUME" >/dev/null 2>&1 ||
      docker volume create --label "$label" "$C_VOLUME" >/dev/null
    "$work/run.sh" "$cname" --label "$label" >/dev/null
  fi
}
cid() { if [ "$compose_v2" = 1 ]; then compose ps -q "$C_SERVICE"; else docker inspect -f '{{.Id}}' "$cname"; fi; }
wait_healthy() {   # CONTAINER: until its health check passes; 1 if it exits or 120 s pass
  i=0
  while :; do
    s=$(docker inspect -f '{{.State.Status}} {{if .State.Health}}{{.State.Health.Status}}{{end}}' "$1")
    case $s in
      "running healthy") return 0 ;;
      exited*|dead*|restarting*) echo "   container exited: $s"; docker logs --tail 30 "$1"; return 1 ;;
    esac
    i=$((i + 1))
    [ $i -lt 1200 ] || { echo "   not healthy after 120 s: $s"; docker logs --tail 30 "$1"; return 1; }
    sleep 0.1
  done
}
# SERVER_RESTART for the suite: kill -9 (SIGKILL to the container's init: the server dies
# without closing the database), start the same container again, wait for /healthz.
cat >"$work/restart.sh" <<EOS
#!/bin/sh
set -eu
c=\$(docker ps -aq --filter name='^$cname\$')
[ -n "\$c" ] || c=\$(docker ps -aq --filter label=com.docker.compose.project='$project')
docker kill -s KILL "\$c" >/dev/null
i=0
while [ "\$(docker inspect -f '{{.State.Running}}' "\$c")" = true ]; do
  i=\$((i + 1)); [ \$i -lt 300 ] || { echo "restart.sh: still running after kill -9" >&2; exit 1; }
  sleep 0.1
done
docker start "\$c" >/dev/null
i=0
until curl -fs -o /dev/null '$URL/healthz'; do
  i=\$((i + 1)); [ \$i -lt 1200 ] || { echo "restart.sh: no /healthz 120 s after the restart" >&2; exit 1; }
  sleep 0.1
done
EOS
chmod +x "$work/restart.sh"

say "container on a new volume"
t=$(date +%s.%N)
up
c1=$(cid)
if ! wait_healthy "$c1"; then echo "FAIL: the container never became healthy"; exit 1; fi
timing "run to healthy (new volume)" "$(since "$t") s"
echo "   healthy after $(since "$t") s"
# The server's own process (host view: no user namespace here), not just the image's USER.
uids=$(docker top "$c1" -eo pid,uid,comm | awk '$3 == "drivetrain" { print $2 }')
if [ -z "$uids" ]; then fail "no drivetrain process in the container"
elif echo "$uids" | grep -qx 0; then fail "the server runs as root"
else echo "   server process uid $uids"; fi

say "API suite against $URL (SERVER_RESTART: kill -9, start again)"
t=$(date +%s.%N)
BASE_URL="$URL" TOKEN="$TOKEN" SERVER_RESTART="$work/restart.sh" DRIVETRAIN_BIN="$nbin/drivetrain" \
  "$nbin/test_server" || fail "the API suite against the container"
timing "API suite against the container" "$(since "$t") s"

say "docker stop with a job running, then a new container on the same volume (upgrade)"
"$PY" docker/testlib.py idle "$URL" "$TOKEN" 300 || fail "jobs left running after the suite"
"$PY" docker/testlib.py snapshot "$URL" "$TOKEN" "$work/before.json" || fail "snapshot of the jobs"
# A job of some seconds (20 s simulated),
# seen running before the stop (curl: quicker than starting python on a loaded machine).
job=$("$PY" docker/testlib.py submit "$URL" "$TOKEN" \
  '{"scenario":"local","output":{"duration":20,"discard":19.8},"label":"docker-test-stop"}')
i=0
while :; do
  st=$(curl -fs -H "Authorization: Bearer $TOKEN" "$URL/v1/jobs/$job" |
       grep -o '"state":"[a-z]*"' | head -n 1 | cut -d'"' -f4) || st=""
  case $st in
    running) break ;;
    succeeded|failed|cancelled) fail "job $job was $st before it was seen running"; break ;;
  esac
  i=$((i + 1)); [ $i -lt 1200 ] || { fail "job $job did not start within 120 s ($st)"; break; }
  sleep 0.1
done
t=$(date +%s.%N)
if [ "$compose_v2" = 1 ]; then compose stop "$C_SERVICE" >/dev/null; else docker stop "$cname" >/dev/null; fi
code=$(docker inspect -f '{{.State.ExitCode}}' "$c1")
echo "   docker stop: exit status $code after $(since "$t") s (server grace ${GRACE}s, docker's ${C_STOP_GRACE}s)"
[ "$code" = 0 ] || fail "exit status $code after docker stop (137: killed at the end of the grace)"
docker logs "$c1" 2>&1 | grep -q "drivetrain serve: stopped" || fail "no 'drivetrain serve: stopped' in the log"
t=$(date +%s.%N)
if [ "$compose_v2" = 1 ]; then up --force-recreate; else docker rm "$cname" >/dev/null; up; fi
c2=$(cid)
[ "$c2" != "$c1" ] || fail "compose did not make a new container"
wait_healthy "$c2" || { echo "FAIL: the new container never became healthy"; exit 1; }
timing "run to healthy (existing volume)" "$(since "$t") s"
"$PY" docker/testlib.py idle "$URL" "$TOKEN" 300 || fail "the interrupted job did not finish"
st=$("$PY" docker/testlib.py state "$URL" "$TOKEN" "$job") || st=gone
[ "$st" = succeeded ] || fail "the job running at docker stop is $st in the new container"
"$PY" docker/testlib.py snapshot "$URL" "$TOKEN" "$work/after.json" >/dev/null || fail "snapshot after the upgrade"
"$PY" docker/testlib.py compare "$work/before.json" "$work/after.json" || status=1
docker stop "$c2" >/dev/null
code=$(docker inspect -f '{{.State.ExitCode}}' "$c2")
[ "$code" = 0 ] || fail "the new container's exit status is $code after docker stop"
if [ "$compose_v2" = 1 ]; then compose rm -f "$C_SERVICE" >/dev/null; else docker rm "$cname" >/dev/null; fi

# ---- bad configurations: exit non-zero at once, saying what is wrong ------------------------
# A container of its own each (no restart), the published port free again.
bad_start() {   # WHAT EXPECTED-TEXT [DT_* assignments...]: the log must contain the text
  what=$1 want=$2; shift 2
  n="$project-bad-$(echo "$what" | tr -c 'a-z0-9\n' '-')"
  if ! env "$@" "$work/run.sh" "$n" --label "$label" --restart no >/dev/null; then
    fail "$what: docker run failed"; return
  fi
  i=0
  while [ "$(docker inspect -f '{{.State.Running}}' "$n")" = true ]; do
    i=$((i + 1))
    [ $i -lt 600 ] || { fail "$what: still running after 60 s"; docker rm -f "$n" >/dev/null; return; }
    sleep 0.1
  done
  code=$(docker inspect -f '{{.State.ExitCode}}' "$n")
  log=$(docker logs "$n" 2>&1 | tail -n 3)
  echo "   $what: exit $code: $log"
  [ "$code" != 0 ] || fail "$what: exit status 0"
  case $log in *"$want"*) ;; *) fail "$what: the log does not say '$want'" ;; esac
  docker rm -f "$n" >/dev/null
}
say "bad configurations"
bad_start "missing token file" "$C_SECRET_TARGET (DRIVETRAIN_TOKEN_FILE or --token-file): No such file" \
  DT_SECRET_FILE=
cp "$work/token" "$work/token-0600"
chmod 0600 "$work/token-0600"     # root's: uid 10001 cannot read it
bad_start "unreadable token file" "$C_SECRET_TARGET (DRIVETRAIN_TOKEN_FILE or --token-file): Permission denied" \
  DT_SECRET_FILE="$work/token-0600"
# A volume that is not empty (so Docker does not copy the image's folder and its owner into
# it) and belongs to root: the server's user cannot create the database in it.
docker volume create --label "$label" "${project}_rootowned" >/dev/null
docker run --rm --label "$label" -u 0 --entrypoint sh -v "${project}_rootowned:/v" "$C_IMAGE" \
  -c 'touch /v/.keep && chown 0:0 /v && chmod 0755 /v'
bad_start "root-owned volume" "its folder $C_VOLUME_TARGET is not writable: Permission denied" \
  DT_VOLUME="${project}_rootowned"
# The suite's volume, database included, mounted read-only.
bad_start "read-only volume" "not writable: Read-only file system" DT_VOLUME="$C_VOLUME" DT_VOLUME_MODE=ro

# ---- the cluster: docker/compose.cluster.yml ----------------------------------------------
# PostgreSQL (its image from the same base) and two nodes of the service image above. The
# API suite runs against node1 while node2 takes jobs too; then a study, node2 killed with
# SIGKILL in the middle of it: every job of the study succeeds, the ones node2 held run
# once more elsewhere after their lease (DRIVETRAIN_LEASE, short here), none twice.
cluster_part() {
say "docker/compose.cluster.yml"
tc=$(date +%s.%N)
od -An -tx1 -N18 /dev/urandom | tr -d ' \n' >"$work/pgpw"
chmod 0644 "$work/pgpw"           # read by postgres (its uid) and drivetrain (10001)
mkdir "$work/cluster" "$work/cluster-defaults"
env -u DRIVETRAIN_TOKEN_SECRET -u DRIVETRAIN_PG_SECRET -u DRIVETRAIN_WORKERS -u DRIVETRAIN_GRACE \
    -u DRIVETRAIN_LEASE -u DRIVETRAIN_NODE1_PORT -u DRIVETRAIN_NODE2_PORT \
  "$PY" docker/testlib.py cluster docker/compose.cluster.yml drivetrain-cluster "$work/cluster-defaults" ||
  { echo "FAIL: docker/compose.cluster.yml"; exit 1; }
(
  # shellcheck disable=SC1091
  . "$work/cluster-defaults/cluster.env"
  bad=0
  [ "$CL_SERVICES" = "postgres node1 node2" ] || { echo "FAIL: services (start order) $CL_SERVICES"; bad=1; }
  [ "$CL_NODE1_HOST_IP:$CL_NODE1_HOST_PORT $CL_NODE2_HOST_IP:$CL_NODE2_HOST_PORT" = \
    "127.0.0.1:8081 127.0.0.1:8082" ] ||
    { echo "FAIL: default node ports $CL_NODE1_HOST_IP:$CL_NODE1_HOST_PORT $CL_NODE2_HOST_IP:$CL_NODE2_HOST_PORT"; bad=1; }
  [ -z "${CL_POSTGRES_HOST_PORT:-}" ] || { echo "FAIL: PostgreSQL is published on $CL_POSTGRES_HOST_PORT"; bad=1; }
  [ "$CL_SECRET_DRIVETRAIN_TOKEN_FILE $CL_SECRET_POSTGRES_PASSWORD_FILE" = \
    "$top/docker/secrets/drivetrain_token $top/docker/secrets/postgres_password" ] ||
    { echo "FAIL: default secrets $CL_SECRET_DRIVETRAIN_TOKEN_FILE $CL_SECRET_POSTGRES_PASSWORD_FILE"; bad=1; }
  [ "$CL_NODE1_ENV_DRIVETRAIN_LEASE" = 30 ] || { echo "FAIL: default lease $CL_NODE1_ENV_DRIVETRAIN_LEASE"; bad=1; }
  for n in NODE1 NODE2; do
    eval "g=\$CL_${n}_STOP_GRACE e=\$CL_${n}_ENV_DRIVETRAIN_GRACE"
    [ "$g" -gt "$e" ] || { echo "FAIL: $n: stop_grace_period ${g}s does not exceed DRIVETRAIN_GRACE ${e}s"; bad=1; }
  done
  exit $bad
) || status=1
CLEASE=${DRIVETRAIN_CLUSTER_LEASE:-5}
PORT1=$((PORT + 1)) PORT2=$((PORT + 2))
DRIVETRAIN_NODE1_PORT=$PORT1 DRIVETRAIN_NODE2_PORT=$PORT2 DRIVETRAIN_PG_SECRET="$work/pgpw" \
DRIVETRAIN_LEASE=$CLEASE \
  "$PY" docker/testlib.py cluster docker/compose.cluster.yml "$cproject" "$work/cluster" ||
  { echo "FAIL: docker/compose.cluster.yml"; exit 1; }
# shellcheck disable=SC1091
. "$work/cluster/cluster.env"
[ "$CL_NODE1_IMAGE $CL_NODE2_IMAGE" = "$C_IMAGE $C_IMAGE" ] ||
  fail "the nodes run $CL_NODE1_IMAGE and $CL_NODE2_IMAGE, not compose.yml's $C_IMAGE (built above)"
[ "$CL_NODE1_DOCKERFILE" = "$C_DOCKERFILE" ] || fail "node1 builds $CL_NODE1_DOCKERFILE, not $C_DOCKERFILE"
[ "$CL_NODE1_HOST_PORT $CL_NODE2_HOST_PORT" = "$PORT1 $PORT2" ] ||
  fail "the node ports ignore DRIVETRAIN_NODE1_PORT/NODE2_PORT ($CL_NODE1_HOST_PORT $CL_NODE2_HOST_PORT)"
[ "$CL_SECRET_POSTGRES_PASSWORD_FILE" = "$work/pgpw" ] || fail "the password secret ignores DRIVETRAIN_PG_SECRET"
[ "$CL_NODE1_ENV_DRIVETRAIN_LEASE $CL_NODE2_ENV_DRIVETRAIN_LEASE" = "$CLEASE $CLEASE" ] ||
  fail "the lease ignores DRIVETRAIN_LEASE"
for db in "$CL_NODE1_ENV_DRIVETRAIN_DB" "$CL_NODE2_ENV_DRIVETRAIN_DB"; do
  case $db in
    postgresql://*:*@*) fail "a node's DRIVETRAIN_DB carries a password: $db" ;;
    "postgresql://$CL_POSTGRES_ENV_POSTGRES_USER@postgres:5432/$CL_POSTGRES_ENV_POSTGRES_DB") ;;
    *) fail "a node's DRIVETRAIN_DB $db is not the postgres service's role and database" ;;
  esac
done
echo "   $CL_SERVICES; node1 127.0.0.1:$PORT1, node2 127.0.0.1:$PORT2 -> $CL_NODE1_PORT; lease ${CLEASE}s (test)"

say "image $CL_POSTGRES_IMAGE (docker build on $base)"
t=$(date +%s.%N)
old_ids=$(docker image inspect -f '{{.Id}}' "$CL_POSTGRES_IMAGE" 2>/dev/null) || true
if ! DOCKER_BUILDKIT=${DOCKER_BUILDKIT:-0} docker build --build-arg DEBIAN_IMAGE="$base" \
       -t "$CL_POSTGRES_IMAGE" -f "$CL_POSTGRES_DOCKERFILE" "$CL_POSTGRES_CONTEXT" >"$work/pg-build.log" 2>&1; then
  tail -n 40 "$work/pg-build.log"; echo "FAIL: docker build of $CL_POSTGRES_IMAGE"; exit 1
fi
new_id=$(docker image inspect -f '{{.Id}}' "$CL_POSTGRES_IMAGE")
[ -z "$old_ids" ] || [ "$old_ids" = "$new_id" ] || docker rmi "$old_ids" >/dev/null 2>&1 || true
ran=$(grep -c -e '---> Running in' "$work/pg-build.log" || true)
size=$(docker image inspect -f '{{.Size}}' "$CL_POSTGRES_IMAGE")
timing "postgres image build" "$(since "$t") s ($ran steps run), $((size / 1000000)) MB"
echo "   $((size / 1000000)) MB, $ran steps run, the rest from cache"

say "cluster up: $CL_SERVICES"
t=$(date +%s.%N)
ccompose() { docker compose -p "$cproject" -f "$top/docker/compose.cluster.yml" "$@"; }
cluster_ok=1
if [ "$compose_v2" = 1 ]; then
  DRIVETRAIN_NODE1_PORT=$PORT1 DRIVETRAIN_NODE2_PORT=$PORT2 DRIVETRAIN_PG_SECRET="$work/pgpw" \
  DRIVETRAIN_LEASE=$CLEASE ccompose up -d --no-build --wait >/dev/null || cluster_ok=0
else
  docker network create --label "$label" "$CL_NETWORK" >/dev/null
  for v in $CL_VOLUMES; do docker volume create --label "$label" "$v" >/dev/null; done
  for svc in $CL_SERVICES; do
    V=$(echo "$svc" | tr 'a-z' 'A-Z')
    eval "deps=\$CL_${V}_WAIT_HEALTHY"
    for d in $deps; do
      eval "dc=\$CL_$(echo "$d" | tr 'a-z' 'A-Z')_CONTAINER"
      wait_healthy "$dc" || { cluster_ok=0; break 2; }
    done
    "$work/cluster/run-$svc.sh" --label "$label" >/dev/null || { cluster_ok=0; break; }
  done
fi
for c in "$CL_POSTGRES_CONTAINER" "$CL_NODE1_CONTAINER" "$CL_NODE2_CONTAINER"; do
  [ "$cluster_ok" = 1 ] || break
  wait_healthy "$c" || cluster_ok=0
done
[ "$cluster_ok" = 1 ] || { echo "FAIL: the cluster did not come up"; exit 1; }
timing "cluster up (PostgreSQL initdb, two nodes) to healthy" "$(since "$t") s"
echo "   healthy after $(since "$t") s"
URL1="http://127.0.0.1:$PORT1" URL2="http://127.0.0.1:$PORT2"
psql_c() { docker exec "$CL_POSTGRES_CONTAINER" psql -X -q -At -v ON_ERROR_STOP=1 -d "$CL_POSTGRES_ENV_POSTGRES_DB" -c "$1"; }
uids=$(docker top "$CL_POSTGRES_CONTAINER" -eo pid,uid,comm | awk '$3 == "postgres" { print $2 }' | sort -u)
if [ -z "$uids" ]; then fail "no postgres process in $CL_POSTGRES_CONTAINER"
elif echo "$uids" | grep -qx 0; then fail "PostgreSQL runs as root"
else echo "   PostgreSQL process uid $uids"; fi
# The node ids are the server's own (host-pid-random; host = the container's hostname).
h1=$(docker inspect -f '{{.Config.Hostname}}' "$CL_NODE1_CONTAINER")
h2=$(docker inspect -f '{{.Config.Hostname}}' "$CL_NODE2_CONTAINER")
node_of() {   # HOSTNAME: the id of the live node on that host (as node1 sees /v1/nodes)
  "$PY" docker/testlib.py nodes "$URL1" "$TOKEN" | awk -v h="$1" '$2 == h && $3 == "alive" { print $1; exit }'
}
n1=$(node_of "$h1") n2=$(node_of "$h2")
echo "   /v1/nodes on node1:"; "$PY" docker/testlib.py nodes "$URL1" "$TOKEN" | sed 's/^/     /'
[ -n "$n1" ] && [ -n "$n2" ] || fail "/v1/nodes does not show both nodes alive (hosts $h1, $h2)"
[ "$("$PY" docker/testlib.py nodes "$URL2" "$TOKEN" | awk '$3 == "alive"' | wc -l)" -ge 2 ] ||
  fail "/v1/nodes on node2 does not show both nodes alive"

# SERVER_RESTART for the suite: node1 killed (-9) and started again; node2 goes on.
cat >"$work/cluster-restart.sh" <<EOS
#!/bin/sh
set -eu
docker kill -s KILL '$CL_NODE1_CONTAINER' >/dev/null
i=0
while [ "\$(docker inspect -f '{{.State.Running}}' '$CL_NODE1_CONTAINER')" = true ]; do
  i=\$((i + 1)); [ \$i -lt 300 ] || { echo "cluster-restart.sh: still running after kill -9" >&2; exit 1; }
  sleep 0.1
done
docker start '$CL_NODE1_CONTAINER' >/dev/null
i=0
until curl -fs -o /dev/null '$URL1/healthz'; do
  i=\$((i + 1)); [ \$i -lt 1200 ] || { echo "cluster-restart.sh: no /healthz 120 s after the restart" >&2; exit 1; }
  sleep 0.1
done
EOS
chmod +x "$work/cluster-restart.sh"
say "API suite against node1 ($URL1) while node2 takes jobs too (SERVER_RESTART: node1 kill -9, start again)"
t=$(date +%s.%N)
BASE_URL="$URL1" TOKEN="$TOKEN" SERVER_RESTART="$work/cluster-restart.sh" DRIVETRAIN_BIN="$nbin/drivetrain" \
  "$nbin/test_server" || fail "the API suite against node1 of the cluster"
timing "API suite against node1 of the cluster" "$(since "$t") s"
"$PY" docker/testlib.py idle "$URL1" "$TOKEN" 300 || fail "jobs left running after the suite (cluster)"
byn=$(psql_c "SELECT coalesce(node, '-') || ' ' || count(*) FROM jobs GROUP BY node ORDER BY node") ||
  fail "psql in the postgres container"
echo "   jobs by the node that ran them last:"; echo "$byn" | sed 's/^/     /'
echo "$byn" | grep -q "^$n2 [1-9]" || fail "node2 ($n2) ran none of the suite's jobs"

say "a study, node2 killed (SIGKILL) in the middle of it"
# 24 points of ~1 s of CPU each, a baseline; jobs summaries only.
sid=$("$PY" docker/testlib.py post "$URL1" "$TOKEN" /v1/studies \
  '{"base":{"scenario":"local","output":{"duration":3,"discard":0.5}},
    "factors":[{"path":"params.defects.local.depth","from":0.01,"to":0.4,"count":24}],
    "label":"docker-cluster-kill"}') || fail "POST /v1/studies"
sseq=$(psql_c "SELECT seq FROM studies WHERE id = '$sid'")
i=0
until [ "$(psql_c "SELECT count(*) FROM jobs WHERE study_seq = $sseq AND state = 'running' AND node = '$n2'")" -gt 0 ]; do
  i=$((i + 1)); [ $i -lt 600 ] || { fail "node2 ran no job of the study within 60 s"; break; }
  sleep 0.1
done
docker kill -s KILL "$CL_NODE2_CONTAINER" >/dev/null
tk=$(date +%s.%N)
# What node2 held when it died: its running claims, until their leases lapse.
held=$(psql_c "SELECT id FROM jobs WHERE study_seq = $sseq AND state = 'running' AND node = '$n2' ORDER BY id")
echo "   node2 killed holding $(echo "$held" | grep -c . || true) job(s) of the study"
res=$("$PY" docker/testlib.py study-wait "$URL1" "$TOKEN" "$sid" 300) || res="?"
echo "   study $sid: $res (state total succeeded failed cancelled), $(since "$tk") s after the kill"
set -- $res
[ "${1:-}" = succeeded ] && [ "${2:-0}" -gt 0 ] && [ "${2:-}" = "${3:-}" ] ||
  fail "the study after node2's death: $res"
# Exactly once: claims counted in the store. Every job succeeded; those node2 held were
# claimed twice (node2, then another node), every other once.
twice=$(psql_c "SELECT id FROM jobs WHERE study_seq = $sseq AND attempts = 2 ORDER BY id")
other=$(psql_c "SELECT count(*) FROM jobs WHERE study_seq = $sseq AND (state <> 'succeeded' OR attempts NOT IN (1, 2))")
[ "$twice" = "$held" ] || fail "jobs claimed twice: [$twice], node2 held [$held]"
[ "$other" = 0 ] || fail "$other job(s) of the study not succeeded or claimed other than once (twice if node2 held them)"
for j in $held; do
  [ "$(psql_c "SELECT node FROM jobs WHERE id = '$j'")" != "$n2" ] || fail "job $j, held by node2, still names it"
done
# node2's heartbeat stopped: after a lease it is listed, not alive; node1 is.
i=0
while "$PY" docker/testlib.py nodes "$URL1" "$TOKEN" | awk -v n="$n2" '$1 == n && $3 == "alive"' | grep -q .; do
  i=$((i + 1)); [ $i -lt 300 ] || { fail "node2 still alive in /v1/nodes 30 s after its death"; break; }
  sleep 0.1
done
st=$("$PY" docker/testlib.py nodes "$URL1" "$TOKEN")
echo "   /v1/nodes after:"; echo "$st" | sed 's/^/     /'
echo "$st" | awk -v n="$n2" '$1 == n && $3 == "dead"' | grep -q . || fail "/v1/nodes does not list node2 ($n2) as not alive"
echo "$st" | awk -v h="$h1" '$2 == h && $3 == "alive"' | grep -q . || fail "/v1/nodes: no live node on node1's host $h1"
timing "cluster part in all" "$(since "$tc") s"
}
if docker run --rm --entrypoint /usr/local/bin/drivetrain "$C_IMAGE" serve --help 2>&1 | grep -q 'postgresql://'; then
  cluster_part
else
  # A build without the PostgreSQL driver (no libpq at build time, DT_POSTGRESQL=OFF): the
  # nodes could not start; said, not failed (tests/cluster skip the same way).
  say "cluster part not run: the image's drivetrain serve has no PostgreSQL backend (serve --help names no postgresql://)"
fi

timing "container part in all" "$(since "$T0") s"
echo "== docker/test.sh: times$timings"
if [ "$status" = 0 ]; then echo "docker/test.sh: passed"; else echo "docker/test.sh: FAILED"; fi
exit "$status"
