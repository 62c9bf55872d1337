#!/bin/sh
# The main job: installs what is missing, builds in Release and starts the HTTP service
# (drivetrain serve) on 127.0.0.1:8080 with its database under ./var/. Extra arguments go
# to `drivetrain serve` (see `drivetrain serve --help`).
set -eu
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$(nproc)"
exec build/release/drivetrain serve "$@"
