# vemx-server image, two stages on Debian 12:
#   build    the packages of scripts/packages.txt (installed by scripts/setup, the same script and list as on a
#            bare machine), a Release build of the executables and the Debian package, vemx_VERSION_amd64.deb
#            (packaging/packaging.cmake: its Depends computed from the executables' shared libraries);
#   runtime  that package, installed as on a robot's computer (apt resolves its dependencies: no compiler, no
#            -dev package). The server runs as the non-root user vemx.
#
# Build from the repository root (docker/compose.yaml does this for you):
#   docker build -f docker/Dockerfile -t vemx .
# Run by hand (the token file's first line is the token; it must be readable by the image's user, uid VEMX_UID):
#   docker run -d -p 127.0.0.1:7878:7878 -v vemx-data:/var/lib/vemx \
#     -v "$PWD/docker/vemx_token.txt:/run/secrets/vemx_token:ro" vemx
# tests/docker/docker_image_test.sh builds this image and runs a trial and the health check in it, and installs,
# runs and purges the package in a clean debian:12 container.

FROM debian:12 AS build
ARG VEMX_JOBS=2
SHELL ["/bin/bash", "-o", "pipefail", "-c"]

WORKDIR /opt/vemx/src

# Packages first, in their own layer (rebuilt only when the list or the script changes). VEMX_SETUP_NO_BUILD=1
# makes scripts/setup only install, VEMX_SETUP_TOOLS=0 only the build's list, scripts/packages.txt (apt-get
# install -y -q --no-install-recommends); no other package is installed in this stage.
COPY scripts/packages.txt scripts/setup scripts/
RUN VEMX_SETUP_NO_BUILD=1 VEMX_SETUP_TOOLS=0 bash scripts/setup \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/*

# The whole source (.dockerignore leaves out the build trees, vemx-data/, demo-out/, .git and the token file);
# only the executables the package ships are built, for the prefix /usr, and packed.
COPY . .
RUN cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
 && cmake --build build -j"${VEMX_JOBS}" --target vemx-server vemx vemx-explore vemx-sim vemx-memory vemx-train vemx_packaging_files \
 && (cd build && cpack -G DEB) \
 && install -d /opt/vemx/deb \
 && install -m 0644 build/vemx_*_amd64.deb /opt/vemx/deb/

FROM debian:12 AS runtime

# The uid/gid of the user the server runs as. Compose's file secrets are bind mounts that keep the host file's
# owner and mode, so the token file must be readable by this uid (build with your own uid, or chown the file).
ARG VEMX_UID=10001
ARG VEMX_GID=10001
SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# The image's user before the package, so that the package's postinst keeps it (and its uid) rather than making one.
RUN if [ "${VEMX_UID}" = 0 ] || [ "${VEMX_GID}" = 0 ]; then \
      echo "VEMX_UID/VEMX_GID 0: vemx-server must not run as root (as root, keep 10001 and chown the token file)" >&2; \
      exit 1; \
    fi \
 && groupadd --system --non-unique --gid "${VEMX_GID}" vemx \
 && useradd --system --uid "${VEMX_UID}" --gid vemx --create-home --home-dir /home/vemx \
      --shell /usr/sbin/nologin vemx \
 && install -d -o vemx -g vemx -m 0750 /var/lib/vemx

# The package and what it depends on, nothing recommended (so no Python: `vemx experiment` here writes the
# figures' CSVs and says at once that drawing them needs python3-matplotlib). The image takes its token as a
# secret (/run/secrets/vemx_token), so the token the package made for a system service is removed.
COPY --from=build /opt/vemx/deb/ /tmp/vemx-deb/
RUN apt-get update -q --error-on=any \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends /tmp/vemx-deb/vemx_*_amd64.deb \
 && rm -rf /tmp/vemx-deb /etc/vemx/token \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/*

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
