# docker compose -f docker/compose.yaml up --build
# The store (SQLite) lives in the named volume, so datasets, models and jobs survive
# `docker compose down` and image rebuilds (`down -v` removes it).
services:
  aerorom:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: aerorom:latest
    ports:
      - "8080:8080"
    environment:
      AEROROM_LISTEN: "0.0.0.0:8080"
      AEROROM_DATABASE_URL: "sqlite:///data/aerorom.db?mode=rwc"
      AEROROM_LOG__FORMAT: "json"
      AEROROM_JOBS__WORKERS: "2"
    volumes:
      - aerorom-data:/data
    # Longer than server.shutdown_grace_seconds (30 s), so running jobs can finish or
    # release their leases before the container is killed.
    stop_grace_period: 40s
    restart: unless-stopped

volumes:
  aerorom-data:
