#!/bin/sh
# The container test: builds the image, starts it with compose on a fresh volume, runs the
# whole API suite (tests/server/test_server, black-box mode) against it, checks that the
# server runs as non-root and stops cleanly (exit 0) on `docker compose stop`, and tears
# everything down, volume included, whatever happens.
#
# Exit status: 0 passed; 1 failed; 77 not run because this machine has no Docker engine (or
# no compose v2 plugin). The test command (scripts/test.sh) prints the 77 case and goes on.
#
# The suite is the native build of the same sources (build/docker-native, Release, like the
# image), so its byte-for-byte comparisons with `drivetrain run` compare like with like.
# SERVER_RESTART kill -9s the container (SIGKILL to its init, so the server dies without
# closing the database) and brings it up again on the same volume, waiting for /healthz.
# Variables: DRIVETRAIN_PORT (18080), the host port on 127.0.0.1; DRIVETRAIN_WORKERS (2).
set -eu
cd "$(dirname "$0")/.."
top=$(pwd)
if ! docker info >/dev/null 2>&1; then
  echo "docker/test.sh: no Docker engine on this machine: container test not run"
  exit 77
fi
if ! docker compose version >/dev/null 2>&1; then
  echo "docker/test.sh: no 'docker compose' (v2 plugin) on this machine: container test not run"
  exit 77
fi

echo "== docker/test.sh: native test client (build/docker-native, Release)"
cmake -S . -B build/docker-native -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/docker-native -j "$(nproc)" --target drivetrain test_server >/dev/null

work=$(mktemp -d /tmp/dt-docker-test-XXXXXX)
od -An -tx1 -N24 /dev/urandom | tr -d ' \n' >"$work/token"
chmod 0644 "$work/token"          # the container's user (uid 10001) reads the secret
export DRIVETRAIN_TOKEN_SECRET="$work/token"
export DRIVETRAIN_PORT="${DRIVETRAIN_PORT:-18080}"
export DRIVETRAIN_WORKERS="${DRIVETRAIN_WORKERS:-2}"
project=drivetrain-test
compose() { docker compose -p "$project" -f "$top/docker/compose.yml" "$@"; }
cleanup() {
  compose down -v --remove-orphans >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

cat >"$work/restart.sh" <<EOS
#!/bin/sh
# SERVER_RESTART for the API suite: kill -9, then up again on the same volume.
set -eu
export DRIVETRAIN_TOKEN_SECRET='$DRIVETRAIN_TOKEN_SECRET' DRIVETRAIN_PORT='$DRIVETRAIN_PORT' \
       DRIVETRAIN_WORKERS='$DRIVETRAIN_WORKERS'
docker compose -p '$project' -f '$top/docker/compose.yml' kill -s SIGKILL drivetrain
docker compose -p '$project' -f '$top/docker/compose.yml' up -d --wait drivetrain
EOS
chmod +x "$work/restart.sh"

echo "== docker/test.sh: image and container"
compose build
compose down -v --remove-orphans >/dev/null 2>&1 || true   # a fresh volume
compose up -d --wait

status=0
uid=$(compose exec -T drivetrain id -u)
if [ "$uid" = 0 ]; then echo "FAIL: the server runs as root"; status=1; fi

echo "== docker/test.sh: API suite against http://127.0.0.1:$DRIVETRAIN_PORT"
BASE_URL="http://127.0.0.1:$DRIVETRAIN_PORT" TOKEN="$(cat "$work/token")" \
SERVER_RESTART="$work/restart.sh" DRIVETRAIN_BIN="$top/build/docker-native/server/drivetrain" \
  build/docker-native/tests/server/test_server || status=1

echo "== docker/test.sh: graceful stop"
cid=$(compose ps -q drivetrain)
compose stop drivetrain
code=$(docker inspect -f '{{.State.ExitCode}}' "$cid")
if [ "$code" != 0 ]; then echo "FAIL: exit status $code after docker compose stop"; status=1; fi
if ! compose logs drivetrain 2>&1 | grep -q "drivetrain serve: stopped"; then
  echo "FAIL: no clean stop in the container's log"; status=1
fi
if [ "$status" = 0 ]; then echo "docker/test.sh: passed"; else
  compose logs --tail 50 drivetrain || true
  echo "docker/test.sh: FAILED"
fi
exit "$status"
