# vemx-server image, two stages on Debian 12:
#   build    the packages of scripts/packages.txt (installed by scripts/setup, the same script and list as on a
#            bare machine), a Release build of vemx-server and vemx only, and the list of the Debian packages
#            that own their shared libraries (docker/runtime-packages.sh);
#   runtime  exactly those packages, the two executables and the shipped default models: no compiler, no -dev
#            package. The server runs as the non-root user vemx.
#
# Build from the repository root (docker/compose.yaml does this for you):
#   docker build -f docker/Dockerfile -t vemx .
# Run by hand (the token file's first line is the token; it must be readable by the image's user, uid VEMX_UID):
#   docker run -d -p 127.0.0.1:7878:7878 -v vemx-data:/var/lib/vemx \
#     -v "$PWD/docker/vemx_token.txt:/run/secrets/vemx_token:ro" vemx
# tests/docker/docker_image_test.sh builds this image and runs a trial and the health check in it.

FROM debian:12 AS build
ARG VEMX_JOBS=2
SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# The source tree is built here: vemx-server bakes in <source>/model_store/defaults as its default_models folder,
# so the runtime stage puts that folder at the same path.
WORKDIR /opt/vemx/src

# Packages first, in their own layer (rebuilt only when the list or the script changes). VEMX_SETUP_NO_BUILD=1
# makes scripts/setup only install, VEMX_SETUP_TOOLS=0 only the build's list, scripts/packages.txt (apt-get
# install -y -q --no-install-recommends); no other package is installed in this stage.
COPY scripts/packages.txt scripts/setup scripts/
RUN VEMX_SETUP_NO_BUILD=1 VEMX_SETUP_TOOLS=0 bash scripts/setup \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/*

# The whole source (.dockerignore leaves out the build trees, vemx-data/, demo-out/, .git and the token file);
# only the three executables the image ships are built (vemx-explore: what each task of a Slurm experiment runs,
# README "Experiments on a Slurm cluster"). Then the runtime stage's package list: the owners of every library
# ldd resolves for them, and the dlopen'ed ones of docker/dlopen-packages.txt.
COPY . .
RUN cmake -S . -B build -DCMAKE_BUILD_TYPE=Release \
 && cmake --build build -j"${VEMX_JOBS}" --target vemx-server vemx vemx-explore \
 && install -d /opt/vemx/bin \
 && install -m 0755 build/bin/vemx-server build/bin/vemx build/bin/vemx-explore /opt/vemx/bin/ \
 && bash docker/runtime-packages.sh /opt/vemx/bin/vemx-server /opt/vemx/bin/vemx /opt/vemx/bin/vemx-explore > /opt/vemx/runtime-packages.txt

FROM debian:12 AS runtime

# The uid/gid of the user the server runs as. Compose's file secrets are bind mounts that keep the host file's
# owner and mode, so the token file must be readable by this uid (build with your own uid, or chown the file).
ARG VEMX_UID=10001
ARG VEMX_GID=10001
SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# Only the runtime libraries: the packages of the build stage's list, their dependencies and nothing recommended.
COPY --from=build /opt/vemx/runtime-packages.txt /opt/vemx/runtime-packages.txt
RUN apt-get update -q --error-on=any \
 && DEBIAN_FRONTEND=noninteractive xargs -a /opt/vemx/runtime-packages.txt \
      apt-get install -y -q --no-install-recommends \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/*

RUN if [ "${VEMX_UID}" = 0 ] || [ "${VEMX_GID}" = 0 ]; then \
      echo "VEMX_UID/VEMX_GID 0: vemx-server must not run as root (as root, keep 10001 and chown the token file)" >&2; \
      exit 1; \
    fi \
 && groupadd --system --non-unique --gid "${VEMX_GID}" vemx \
 && useradd --system --uid "${VEMX_UID}" --gid vemx --create-home --home-dir /home/vemx \
      --shell /usr/sbin/nologin vemx \
 && install -d -o vemx -g vemx -m 0750 /var/lib/vemx

# The shipped checkpoints, where vemx-server (stored and tagged at its first start) and vemx-explore look for them.
COPY --from=build /opt/vemx/src/model_store/defaults /opt/vemx/src/model_store/defaults
COPY --from=build /opt/vemx/bin/vemx-server /opt/vemx/bin/vemx /opt/vemx/bin/vemx-explore /usr/local/bin/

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
