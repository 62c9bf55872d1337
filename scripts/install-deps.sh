#!/bin/sh
# Installs every Debian 12 package drivetrain needs to build, run and test.
# Idempotent: packages already present are skipped by apt-get. Run as root.
# WITH_BROWSER=1 adds the browser test's; BUILD_ONLY=1 leaves out what only tests use.
set -eu
PKGS="build-essential cmake pkg-config git curl ca-certificates
      libmicrohttpd-dev libcjson-dev libsqlite3-dev sqlite3
      libfftw3-dev liblapacke-dev liblapack-dev libblas-dev
      libosmesa6-dev libpng-dev libfreetype-dev fonts-dejavu-core zlib1g-dev
      libcurl4-openssl-dev clang clang-format libclang-rt-14-dev bc
      libpq-dev postgresql-15"
if [ "${WITH_BROWSER:-0}" = 1 ]; then PKGS="$PKGS chromium chromium-driver python3"; fi
# BUILD_ONLY=1 (docker/Dockerfile's build stage): only what building needs, without the test
# and fuzzing tools (clang and its runtime are ~0.5 GB of the image build's downloads) and
# without the PostgreSQL server the tests start (scripts/pg-cluster.sh); libpq-dev stays
# (the store's PostgreSQL driver; a running server needs only libpq5).
if [ "${BUILD_ONLY:-0}" = 1 ]; then
  PKGS=$(for p in $PKGS; do
    case $p in
      clang|clang-format|libclang-rt-*|bc|sqlite3|git|chromium*|python3|postgresql-*) ;;
      *) echo "$p" ;;
    esac
  done)
fi
# bench/solver_bench (the CVODE peer) only; the build skips it without SUNDIALS
if [ "${WITH_BENCH:-0}" = 1 ]; then PKGS="$PKGS libsundials-dev"; fi
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends $missing
fi
