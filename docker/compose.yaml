# docker compose -f docker/compose.yaml up --build
# PostgreSQL and two aerorom instances sharing it (one queue, one store), on ports 8081 and
# 8082; put any HTTP load balancer in front that routes by GET /readyz. The database lives in
# the named volume, so datasets, models and jobs survive `docker compose down` and image
# rebuilds (`down -v` removes it). Trust authentication is for this local setup only; for a
# managed database set AEROROM_DATABASE_URL to its URL instead and drop the `postgres`
# service. (Not built here: written without a Docker daemon at hand.)
#
# The instances listen on 0.0.0.0 inside their containers, so they refuse to start without
# bearer tokens (an open service must stay on loopback). Create the tokens' file first, next
# to this one; it is mounted over the image's configuration (any subset of
# config/default.toml), and holds only SHA-256 digests, never the secrets:
#   cargo run --release -- token create --name ci --tenant wing-team --scopes read,write \
#     | jq -r .config >> docker/aerorom.toml     # keep the printed secret for the client
x-aerorom: &aerorom
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: aerorom:latest
  environment:
    AEROROM_LISTEN: "0.0.0.0:8080"
    AEROROM_DATABASE_URL: "postgres://aerorom@postgres:5432/aerorom"
    AEROROM_LOG__FORMAT: "json"
    AEROROM_JOBS__WORKERS: "2"
  volumes:
    - ./aerorom.toml:/etc/aerorom/config.toml:ro
  depends_on:
    postgres:
      condition: service_healthy
  # Longer than server.shutdown_grace_seconds (30 s), so running jobs can finish or
  # release their leases before the container is killed; /readyz is 503 meanwhile.
  stop_grace_period: 40s
  restart: unless-stopped

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: aerorom
      POSTGRES_DB: aerorom
      POSTGRES_HOST_AUTH_METHOD: trust
    volumes:
      - aerorom-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "aerorom", "-d", "aerorom"]
      interval: 2s
      retries: 30

  aerorom-1:
    <<: *aerorom
    ports:
      - "8081:8080"

  aerorom-2:
    <<: *aerorom
    ports:
      - "8082:8080"

volumes:
  aerorom-pg:
