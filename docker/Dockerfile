# The drivetrain service image. Build from the repository's top folder:
#   docker build -f docker/Dockerfile -t drivetrain .      (or: docker compose -f docker/compose.yml build)
#
# Two stages on the same base:
#  - build: the -dev packages (scripts/install-deps.sh, the list the test command uses, so
#    the image builds with exactly what is tested, less the test-only tools: BUILD_ONLY=1),
#    then a Release build of `drivetrain`.
#  - runtime: only the shared libraries the binary loads (Debian 12 package names; libpq5
#    for --db postgresql://, docker/compose.cluster.yml; libpq5, libmicrohttpd12, liblapacke
#    and libosmesa6 are opened on first use by dlopen, not linked, so ldd does not list them:
#    they are installed by name and checked below), the DejaVu font the plots use,
#    curl for the health check; the binary and docker/entrypoint.sh; a non-root user; the
#    database on a volume.
# The base is Debian 12 because it still ships libosmesa6 (OSMesa was removed in Mesa 25.1).
# It is pinned by tag only: the image digest could not be looked up on the machine this was
# written on (no registry access). To pin fully, replace both FROM lines with
# debian:12-slim@sha256:<digest> (docker buildx imagetools inspect debian:12-slim).
ARG DEBIAN_IMAGE=debian:12-slim

FROM ${DEBIAN_IMAGE} AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN BUILD_ONLY=1 ./scripts/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# Executables in /build/bin, wherever their sources live.
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DCMAKE_RUNTIME_OUTPUT_DIRECTORY=/build/bin \
 && cmake --build /build -j "$(nproc)" --target drivetrain \
 && /build/bin/drivetrain serve --help >/dev/null

FROM ${DEBIAN_IMAGE} AS runtime
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libmicrohttpd12 libcjson1 libsqlite3-0 libpq5 libfftw3-double3 liblapacke \
      libosmesa6 libpng16-16 libfreetype6 fonts-dejavu-core curl \
 && rm -rf /var/lib/apt/lists/*
RUN groupadd --system --gid 10001 drivetrain \
 && useradd --system --uid 10001 --gid drivetrain --home-dir /var/lib/drivetrain \
      --no-create-home --shell /usr/sbin/nologin drivetrain \
 && install -d -o drivetrain -g drivetrain -m 0750 /var/lib/drivetrain
COPY --from=build /build/bin/drivetrain /usr/local/bin/drivetrain
# Every soname the binary dlopens (the build's dlopen-sonames.txt, from CMake) is here: a
# missing one fails the image's build, not a job. And one real use of LAPACKE.
COPY --from=build /build/dlopen-sonames.txt /tmp/dlopen-sonames.txt
RUN while read -r so; do \
      ldconfig -p | grep -q "^[[:space:]]*$so " || { echo "runtime image lacks $so"; exit 1; }; \
    done </tmp/dlopen-sonames.txt \
 && rm /tmp/dlopen-sonames.txt \
 && drivetrain modal --scenario healthy >/dev/null
COPY docker/entrypoint.sh /usr/local/bin/drivetrain-entrypoint
# Inside the container only: compose publishes the port on the host's loopback.
ENV DRIVETRAIN_LISTEN=0.0.0.0:8080 \
    DRIVETRAIN_DB=/var/lib/drivetrain/drivetrain.db \
    DRIVETRAIN_BIN=/usr/local/bin/drivetrain
USER drivetrain:drivetrain
WORKDIR /var/lib/drivetrain
# A new named volume starts as a copy of this folder, owned by drivetrain.
VOLUME ["/var/lib/drivetrain"]
EXPOSE 8080
# /healthz answers 200 once the store is open and the workers run (no token needed). The
# port follows DRIVETRAIN_LISTEN.
HEALTHCHECK --interval=5s --timeout=3s --start-period=10s --retries=3 \
  CMD curl -fsS -o /dev/null "http://127.0.0.1:${DRIVETRAIN_LISTEN##*:}/healthz" || exit 1
# The server stops on SIGTERM: no new requests, running jobs get DRIVETRAIN_GRACE seconds,
# the rest go back to queued, the database is closed, exit 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/drivetrain-entrypoint"]
