# syntax=docker/dockerfile:1
# aerorom service image. Build from the repository root:
#   docker build -f docker/Dockerfile -t aerorom .
# It listens on 0.0.0.0:8080 inside the container, so it needs bearer tokens: mount a
# configuration file (any subset of config/default.toml) holding their [[auth.tokens]]
# tables, made by `cargo run --release -- token create --name ci --tenant wing-team \
# --scopes read,write | jq -r .config >> aerorom.toml` (keep the printed secret):
#   docker run -p 8080:8080 -v aerorom-data:/data \
#     -v "$PWD/aerorom.toml:/etc/aerorom/config.toml:ro" aerorom
# or, to try it on a desk without tokens (the open mode: every request is served, so publish
# the port on loopback only):
#   docker run -p 127.0.0.1:8080:8080 -e AEROROM_AUTH__ALLOW_OPEN_BEYOND_LOOPBACK=true \
#     -v aerorom-data:/data aerorom
# (tests/it/container.rs runs the binary with this file's ENV and CMD in both ways.)

FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
# Everything the build reads: the sources, the SQL migrations of both stores (embedded by
# include_str!, src/service/store/migrations.rs) and config/default.toml (embedded as the
# defaults).
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY migrations ./migrations
COPY config ./config
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin aerorom \
 && install -m 0755 target/release/aerorom /usr/local/bin/aerorom

FROM debian:bookworm-slim
# SQLite is compiled into the binary, the PostgreSQL driver is pure Rust and the service
# speaks plain HTTP, so the runtime image needs no extra packages.
RUN useradd --system --uid 10001 --user-group --home-dir /data --shell /usr/sbin/nologin aerorom \
 && mkdir -p /data \
 && chown aerorom:aerorom /data
COPY --from=build /usr/local/bin/aerorom /usr/local/bin/aerorom
COPY config/default.toml /etc/aerorom/config.toml
USER aerorom
WORKDIR /data
ENV AEROROM_LISTEN=0.0.0.0:8080 \
    AEROROM_DATABASE_URL=sqlite:///data/aerorom.db?mode=rwc \
    AEROROM_LOG__FORMAT=json
VOLUME ["/data"]
EXPOSE 8080
# SIGTERM starts the graceful shutdown (running jobs get server.shutdown_grace_seconds).
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/aerorom"]
CMD ["serve", "--config", "/etc/aerorom/config.toml"]
