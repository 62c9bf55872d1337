# The PostgreSQL 15 of the cluster (docker/compose.cluster.yml), built on the same Debian 12
# base as the service image and with Debian's own package: nothing is pulled from a
# registry, and the server is the one the native tests use (postgresql-15). Its build
# context is this folder alone, so that editing it leaves the service image's cache alone:
#   docker build -t drivetrain-postgres docker/postgres
#
# The package's post-install step would create a cluster of its own (/var/lib/postgresql/15/
# main); it is switched off, the image's cluster is made on first start in the volume by
# docker/postgres/entrypoint.sh (initdb, the service's role and database), which then runs
# the server as the postgres user in the foreground.
ARG DEBIAN_IMAGE=debian:12-slim
FROM ${DEBIAN_IMAGE}
RUN install -d /etc/postgresql-common \
 && echo 'create_main_cluster = false' >/etc/postgresql-common/createcluster.conf \
 && apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends postgresql-15 \
 && rm -rf /var/lib/apt/lists/* \
 && install -d -o postgres -g postgres -m 0700 /var/lib/postgresql/data \
 && install -d -o postgres -g postgres -m 2775 /var/run/postgresql
COPY entrypoint.sh /usr/local/bin/postgres-entrypoint
ENV PATH=/usr/lib/postgresql/15/bin:$PATH \
    PGDATA=/var/lib/postgresql/data \
    PGPORT=5432
USER postgres
WORKDIR /var/lib/postgresql
# A new named volume starts as a copy of this folder: empty, owned by postgres, 0700.
VOLUME ["/var/lib/postgresql/data"]
EXPOSE 5432
# Ready once it accepts connections to the service's database over TCP (the socket comes up
# during the first start's set-up, before the role and the database exist).
HEALTHCHECK --interval=2s --timeout=3s --start-period=20s --retries=5 \
  CMD pg_isready -q -h 127.0.0.1 -p "$PGPORT" -d "${POSTGRES_DB:-drivetrain}" || exit 1
# SIGINT is PostgreSQL's "fast" shutdown: running transactions are rolled back, the data
# is flushed, exit 0. (SIGTERM, "smart", would wait for the nodes to disconnect.)
STOPSIGNAL SIGINT
ENTRYPOINT ["/usr/local/bin/postgres-entrypoint"]
