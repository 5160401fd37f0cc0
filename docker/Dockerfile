# vemx-server image: Debian 12, exactly the packages of scripts/packages.txt (installed by scripts/setup, the
# same script and list as on a bare machine), a Release build, and the server run as the non-root user vemx.
#
# Build from the repository root (docker/compose.yaml does this for you):
#   docker build -f docker/Dockerfile -t vemx .
# Run by hand (the token file's first line is the token; it must be readable by the image's user, uid VEMX_UID):
#   docker run -d -p 127.0.0.1:7878:7878 -v vemx-data:/var/lib/vemx \
#     -v "$PWD/docker/vemx_token.txt:/run/secrets/vemx_token:ro" vemx
FROM debian:12

# The uid/gid of the user the server runs as. Compose's file secrets are bind mounts that keep the host file's
# owner and mode, so the token file must be readable by this uid (build with your own uid, or chown the file).
ARG VEMX_UID=10001
ARG VEMX_GID=10001
ARG VEMX_JOBS=2

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# The source tree stays here: vemx-server bakes in <source>/model_store/defaults as its default_models folder.
WORKDIR /opt/vemx/src

# Packages first, in their own layer (rebuilt only when the list or the script changes). VEMX_SETUP_NO_BUILD=1
# makes scripts/setup only install the packages listed in scripts/packages.txt (apt-get install -y -q
# --no-install-recommends); no other package is installed in this file.
COPY scripts/packages.txt scripts/setup scripts/
RUN VEMX_SETUP_NO_BUILD=1 bash scripts/setup \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/*

RUN groupadd --system --non-unique --gid "${VEMX_GID}" vemx \
 && useradd --system --uid "${VEMX_UID}" --gid vemx --create-home --home-dir /home/vemx \
      --shell /usr/sbin/nologin vemx \
 && install -d -o vemx -g vemx -m 0750 /var/lib/vemx

# The whole source (.dockerignore leaves out build/, vemx-data/, demo-out/, .git and the token file), built by
# scripts/setup (packages are all present now, so it only runs cmake Release and cmake --build -j$VEMX_JOBS).
# Only the two executables are kept; the build tree is removed in the same layer.
COPY . .
RUN CMAKE_BUILD_TYPE=Release VEMX_JOBS="${VEMX_JOBS}" bash scripts/setup \
 && install -m 0755 build/server/vemx-server build/client/vemx /usr/local/bin/ \
 && rm -rf build

USER vemx
WORKDIR /var/lib/vemx
EXPOSE 7878
# Declared after the chown above, so a new named volume starts out owned by vemx.
VOLUME ["/var/lib/vemx"]

# docker/compose.yaml sets the same check; this one serves a plain `docker run`. Exit 1 for any failure
# (vemx exits 3 when it cannot connect; Docker reserves 2).
HEALTHCHECK --interval=30s --timeout=10s --start-period=30s --retries=3 \
  CMD vemx --server 127.0.0.1:7878 --token-file /run/secrets/vemx_token status > /dev/null || exit 1

# Listening on every interface of the container needs a token file (vemx-server refuses to start without one)
# and TLS, or --insecure: compose.yaml publishes the port on the host's 127.0.0.1 only, so the token never
# leaves the host. To publish it further, mount a certificate and its key and give --tls-cert/--tls-key instead.
# Arguments given to `docker run IMAGE ...` or compose's `command:` are appended (e.g. --workers 4).
ENTRYPOINT ["vemx-server", "--listen", "0.0.0.0:7878", "--insecure", "--data", "/var/lib/vemx", "--token-file", "/run/secrets/vemx_token"]
CMD ["--log-level", "info"]
