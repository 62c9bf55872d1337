# PostgreSQL and two drivetrain nodes sharing it (issue 14): any node answers any request,
# both nodes' workers take jobs from the queue in the database; a node that dies loses
# nothing (its leases lapse, the other node runs its jobs). From the repository's top folder:
#   mkdir -p docker/secrets
#   printf '%s\n' "$(head -c 24 /dev/urandom | base64)" > docker/secrets/drivetrain_token
#   printf '%s\n' "$(head -c 24 /dev/urandom | base64)" > docker/secrets/postgres_password
#   chmod 0644 docker/secrets/*     # read by the containers' users (drivetrain, postgres)
#   docker compose -f docker/compose.cluster.yml up -d --build --wait
# node1 answers on 127.0.0.1:8081, node2 on 127.0.0.1:8082; PostgreSQL publishes no port
# (the nodes reach it by name on the project's network; psql: docker compose -f
# docker/compose.cluster.yml exec postgres psql -d drivetrain). Both images are built from
# the same Debian 12 base: docker/Dockerfile (the service, as in compose.yml) and
# docker/postgres/Dockerfile (Debian's postgresql-15).
# Variables (shell or an .env file beside this one):
#   DRIVETRAIN_NODE1_PORT, DRIVETRAIN_NODE2_PORT   host ports on 127.0.0.1 (8081, 8082)
#   DRIVETRAIN_TOKEN_SECRET     the API token file (./secrets/drivetrain_token)
#   DRIVETRAIN_PG_SECRET        the database password file (./secrets/postgres_password)
#   DRIVETRAIN_WORKERS          simulation threads per node (empty: the server's default)
#   DRIVETRAIN_LEASE            seconds a claim lasts without a heartbeat (30): how long a
#                               dead node's jobs wait before another node takes them
#   DRIVETRAIN_GRACE            seconds running jobs get on stop (20); stop_grace_period above
name: drivetrain-cluster

x-node: &node
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: drivetrain:latest
  init: true                        # tini as PID 1 forwards SIGTERM to the server
  restart: unless-stopped
  depends_on:
    postgres:
      condition: service_healthy
  secrets:
    - drivetrain_token
    - postgres_password
  stop_signal: SIGTERM
  stop_grace_period: 40s

x-node-env: &node-env
  # No password in the URL: docker/entrypoint.sh reads DRIVETRAIN_DB_PASSWORD_FILE into
  # libpq's PGPASSWORD, so it shows neither in `docker inspect` nor in the server's messages.
  DRIVETRAIN_DB: postgresql://drivetrain@postgres:5432/drivetrain
  DRIVETRAIN_DB_PASSWORD_FILE: /run/secrets/postgres_password
  DRIVETRAIN_TOKEN_FILE: /run/secrets/drivetrain_token
  DRIVETRAIN_WORKERS: "${DRIVETRAIN_WORKERS:-}"
  DRIVETRAIN_LEASE: "${DRIVETRAIN_LEASE:-30}"
  DRIVETRAIN_GRACE: "${DRIVETRAIN_GRACE:-20}"
  # No DRIVETRAIN_NODE_ID: each start of a node is a new node in /v1/nodes (HOST-PID-RANDOM,
  # the host being the container's). A fixed id works too, but an id belongs to one live node:
  # a restart under it is refused (exit 1) until the earlier life's lease has lapsed, then
  # takes its claims over (restart: unless-stopped retries; tests/cluster's
  # cluster_failover_same_id).

services:
  postgres:
    build:
      context: postgres
    image: drivetrain-postgres:latest
    init: true
    restart: unless-stopped
    environment:
      POSTGRES_USER: drivetrain
      POSTGRES_DB: drivetrain
      POSTGRES_PASSWORD_FILE: /run/secrets/postgres_password
    secrets:
      - postgres_password
    volumes:
      - postgres-data:/var/lib/postgresql/data
    stop_signal: SIGINT               # PostgreSQL's fast shutdown
    stop_grace_period: 30s
  node1:
    <<: *node
    ports:
      - "127.0.0.1:${DRIVETRAIN_NODE1_PORT:-8081}:8080"
    environment: *node-env
  node2:
    <<: *node
    ports:
      - "127.0.0.1:${DRIVETRAIN_NODE2_PORT:-8082}:8080"
    environment: *node-env

volumes:
  postgres-data:
secrets:
  drivetrain_token:
    file: ${DRIVETRAIN_TOKEN_SECRET:-./secrets/drivetrain_token}
  postgres_password:
    file: ${DRIVETRAIN_PG_SECRET:-./secrets/postgres_password}
