# The drivetrain service. From the repository's top folder:
#   printf '%s\n' "$(head -c 24 /dev/urandom | base64)" > docker/secrets/drivetrain_token
#   chmod 0644 docker/secrets/drivetrain_token     # the container user (uid 10001) reads it
#   docker compose -f docker/compose.yml up -d --build --wait
# Variables (shell or an .env file beside this one):
#   DRIVETRAIN_PORT          host port on 127.0.0.1 (8080)
#   DRIVETRAIN_TOKEN_SECRET  the token file on the host (./secrets/drivetrain_token)
#   DRIVETRAIN_WORKERS       simulation threads (empty: the server's default, the cores)
#   DRIVETRAIN_GRACE         seconds running jobs get on stop (20); stop_grace_period is above
# The health check comes from the image (GET /healthz); `up --wait` waits for it.
name: drivetrain
services:
  drivetrain:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: drivetrain:latest
    init: true                      # tini as PID 1 forwards SIGTERM to the server
    restart: unless-stopped
    ports:
      - "127.0.0.1:${DRIVETRAIN_PORT:-8080}:8080"
    environment:
      DRIVETRAIN_TOKEN_FILE: /run/secrets/drivetrain_token
      DRIVETRAIN_WORKERS: "${DRIVETRAIN_WORKERS:-}"
      DRIVETRAIN_GRACE: "${DRIVETRAIN_GRACE:-20}"
    secrets:
      - drivetrain_token
    volumes:
      - drivetrain-data:/var/lib/drivetrain
    stop_signal: SIGTERM
    stop_grace_period: 40s
volumes:
  drivetrain-data:
secrets:
  drivetrain_token:
    file: ${DRIVETRAIN_TOKEN_SECRET:-./secrets/drivetrain_token}
