# vemx-server, headless, under Docker Compose (Compose v2 `docker compose` or docker-compose 1.29).
# From the repository root:
#   (umask 077 && head -c 32 /dev/urandom | base64 > docker/vemx_token.txt)   # the token: its first line
#   export VEMX_UID=$(id -u) VEMX_GID=$(id -g)    # the server's uid can then read your 0600 token file
#   docker compose -f docker/compose.yaml up -d --build
#   docker compose -f docker/compose.yaml ps       # "(healthy)" once `vemx status` gets an answer
#   build/bin/vemx --token-file docker/vemx_token.txt status    # from the host, through 127.0.0.1:7878
# Trials, reports and uploaded models live in the named volume vemx-data (kept by `down`, removed by `down -v`).
version: "3.8"

services:
  vemx-server:
    # No `image:` here: with one, Compose would first try to pull that name from a registry instead of building.
    build:
      context: ..
      dockerfile: docker/Dockerfile
      # The build's RUN steps fetch Debian packages through the host's network: this also works on an engine
      # without a default bridge (dockerd --bridge=none, as where this project is tested).
      network: host
      args:
        VEMX_UID: "${VEMX_UID:-10001}"
        VEMX_GID: "${VEMX_GID:-10001}"
        VEMX_JOBS: "${VEMX_JOBS:-2}"
    init: true
    restart: unless-stopped
    stop_grace_period: 30s
    ports:
      - "127.0.0.1:7878:7878"
    volumes:
      - vemx-data:/var/lib/vemx
    secrets:
      - vemx_token
    healthcheck:
      test: ["CMD-SHELL", "vemx --server 127.0.0.1:7878 --token-file /run/secrets/vemx_token status > /dev/null || exit 1"]
      interval: 30s
      timeout: 10s
      retries: 3
      start_period: 30s

volumes:
  vemx-data:

secrets:
  vemx_token:
    # Mounted read-only at /run/secrets/vemx_token; never committed (.gitignore) nor sent to the build (.dockerignore).
    file: ./vemx_token.txt
