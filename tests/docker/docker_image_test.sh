#!/usr/bin/env bash
# Builds docker/Dockerfile and runs the image: the server answers `vemx status` with the shipped models, a short
# simulated lstm-inference trial (camera through EGL/Mesa, the ConvLSTM through LibTorch) runs to its end and its
# report holds its values, the image's own health check turns the container healthy, the image runs as vemx and
# holds no compiler and no -dev package, and it is at most VEMX_IMAGE_MAX_BYTES (1.4e9) bytes. Then the Debian
# package the build stage made: lintian finds no error, and in a clean debian:12 container it installs, its
# unit's command line runs a trial, and purging it leaves only the data.
#
# Needs a Docker engine: the one that answers, else one it starts (as root) with VEMX_DOCKERD_ARGS (default
# `--storage-driver=vfs --iptables=false --bridge=none`, which runs without kernel overlay or netfilter support)
# and stops at the end. Without docker.io, or where no engine can start, it exits 77 (CTest: skipped) and says why.
# Where no debian:12 image exists (no registry here) it makes one with mmdebstrap from the host's own apt sources
# (VEMX_DEBIAN_SOURCES, default /etc/apt/sources.list.d/debian.sources or /etc/apt/sources.list) and keeps it.
# The container runs with --network none: its server listens on 0.0.0.0:7878 of the container's own network,
# which has only a loopback interface, and every client runs inside it (docker exec), so the image's ENTRYPOINT
# and HEALTHCHECK run unchanged and nothing listens on the host. The images and the container it made are removed
# at the end (VEMX_DOCKER_KEEP=1 keeps the images, tagged vemx-test-{build,image}:PID).
# Usage: docker_image_test.sh REPOSITORY_ROOT
set -u
root=$(cd "${1:?usage: docker_image_test.sh REPOSITORY_ROOT}" && pwd)
skip_code=77
max_bytes=${VEMX_IMAGE_MAX_BYTES:-1400000000}
jobs=${VEMX_JOBS:-2}
work=$(mktemp -d)
tag=$$
image=vemx-test-image:$tag
build_image=vemx-test-build:$tag
container=vemx-test-$tag
dockerd_pid=""
. "$(dirname "$0")/../support/expect.sh"

skip() { echo "skipped: $*"; exit "$skip_code"; }
elapsed() { local s=$(($(date +%s) - $1)); printf '%dm%02ds' $((s / 60)) $((s % 60)); }
cleanup() {
  if docker info >/dev/null 2>&1; then
    docker rm -f -v "$container" "vemx-test-deb-$tag" >/dev/null 2>&1
    if [ "${VEMX_DOCKER_KEEP:-0}" != 1 ]; then
      # rmi also removes the untagged intermediate layers below each tag that no other image uses.
      docker rmi "$image" "$build_image" >/dev/null 2>&1
    fi
  fi
  if [ -n "$dockerd_pid" ]; then
    kill "$dockerd_pid" 2>/dev/null
    for _ in $(seq 60); do kill -0 "$dockerd_pid" 2>/dev/null || break; sleep 0.5; done
    echo "stopped the Docker engine it started (pid $dockerd_pid)"
  fi
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# (1) An engine: the one that answers, or one started here.
command -v docker >/dev/null || skip "no docker client (the docker.io package, in scripts/packages-tools.txt: run scripts/setup)"
if ! docker info >/dev/null 2>&1; then
  [ -z "${DOCKER_HOST:-}" ] || skip "the Docker engine at DOCKER_HOST=$DOCKER_HOST does not answer"
  command -v dockerd >/dev/null || skip "no Docker engine answers and dockerd is not installed (docker.io: run scripts/setup)"
  [ "$(id -u)" -eq 0 ] || skip "no Docker engine answers, and starting dockerd needs root"
  read -r -a dockerd_args <<<"${VEMX_DOCKERD_ARGS:---storage-driver=vfs --iptables=false --bridge=none}"
  echo "starting dockerd ${dockerd_args[*]}"
  dockerd "${dockerd_args[@]}" >"$work/dockerd.log" 2>&1 &
  dockerd_pid=$!
  for _ in $(seq 120); do
    docker info >/dev/null 2>&1 && break
    kill -0 "$dockerd_pid" 2>/dev/null || break
    sleep 0.5
  done
  if ! docker info >/dev/null 2>&1; then
    echo "dockerd's last lines:"; tail -n 5 "$work/dockerd.log" | sed 's/^/    /'
    kill "$dockerd_pid" 2>/dev/null; wait "$dockerd_pid" 2>/dev/null; dockerd_pid=""
    skip "dockerd cannot start here (its last lines above)"
  fi
fi
echo "ok   Docker engine $(docker version -f '{{.Server.Version}}' 2>/dev/null), storage driver $(docker info -f '{{.Driver}}' 2>/dev/null)"

# (2) The base image, debian:12, made from the Debian archive if there is none.
if ! docker image inspect debian:12 >/dev/null 2>&1; then
  command -v mmdebstrap >/dev/null || skip "no debian:12 image and no mmdebstrap to make one (run scripts/setup)"
  sources=${VEMX_DEBIAN_SOURCES:-}
  if [ -z "$sources" ]; then
    for f in /etc/apt/sources.list.d/debian.sources /etc/apt/sources.list; do
      [ -s "$f" ] && { sources=$f; break; }
    done
  fi
  started=$(date +%s)
  # Without a sources file mmdebstrap takes its default Debian mirror.
  if ! mmdebstrap --variant=minbase bookworm "$work/base.tar" ${sources:+"$sources"} >"$work/mmdebstrap.log" 2>&1 ||
     ! docker import "$work/base.tar" debian:12 >/dev/null; then
    fail "cannot make the debian:12 base image with mmdebstrap (sources: ${sources:-its default}):"
    tail -n 20 "$work/mmdebstrap.log" | sed 's/^/    /'
    exit 1
  fi
  rm -f "$work/base.tar"
  echo "ok   made the debian:12 base image with mmdebstrap from ${sources:-its default mirror} in $(elapsed "$started")"
fi

# (3) The image. The build stage is tagged too, so that the clean-up removes it. --network host: with
# --bridge=none the build's RUN steps have no other network to fetch the Debian packages through.
# The legacy builder keeps each step as an image (removed with the tags; BuildKit's cache could not be told apart
# from others'), and --force-rm leaves no container of a failed step behind.
build_args=(--build-arg VEMX_JOBS="$jobs")
uid=10001
if [ "$(id -u)" -ne 0 ]; then
  # Not root: the token file cannot be given to uid 10001, so the image's user gets this user's uid.
  uid=$(id -u)
  build_args+=(--build-arg VEMX_UID="$uid" --build-arg VEMX_GID="$(id -g)")
fi
started=$(date +%s)
took=()
for target in build runtime; do
  name=$build_image
  [ "$target" = runtime ] && name=$image
  stage_started=$(date +%s)
  if ! DOCKER_BUILDKIT=0 docker build --network host --force-rm --target "$target" "${build_args[@]}" \
       -f "$root/docker/Dockerfile" -t "$name" "$root" >"$work/build-$target.log" 2>&1; then
    fail "docker build --target $target failed; its last lines:"
    tail -n 40 "$work/build-$target.log" | sed 's/^/    /'
    exit 1
  fi
  took+=("$target stage $(elapsed "$stage_started")")
done
echo "ok   built the image in $(elapsed "$started") (-j$jobs; ${took[0]}, ${took[1]})"

size=$(docker image inspect -f '{{.Size}}' "$image")
if [ "$size" -le "$max_bytes" ]; then
  echo "ok   image size $size bytes (at most $max_bytes)"
else
  fail "image size $size bytes, over $max_bytes"
fi
user=$(docker image inspect -f '{{.Config.User}}' "$image")
[ "$user" = vemx ] && echo "ok   the image's user is vemx" || fail "the image's user is '$user', not vemx"

# (4) The container: the image's own ENTRYPOINT, CMD-replacing arguments, and HEALTHCHECK, only more often.
# The token file must be private (vemx-server refuses one open to others) and readable by the image's user.
(umask 077 && head -c 32 /dev/urandom | base64 >"$work/token")
[ "$(id -u)" -ne 0 ] || chown "$uid:$uid" "$work/token"
started=$(date +%s)
if ! docker run -d --name "$container" --network none \
     --health-interval=2s --health-start-period=60s --health-timeout=10s --health-retries=3 \
     -v "$work/token:/run/secrets/vemx_token:ro" "$image" --log-level info --workers 2 >/dev/null; then
  fail "docker run failed"
  exit 1
fi
vemx() { docker exec "$container" vemx --token-file /run/secrets/vemx_token "$@"; }
for _ in $(seq 60); do
  vemx status >/dev/null 2>&1 && break
  [ "$(docker inspect -f '{{.State.Running}}' "$container")" = true ] || break
  sleep 1
done
expect "vemx status answers inside the container, with the shipped models" 0 "baseline-convlstm" -- vemx status
expect "vemx status lists baseline-vae" 0 "baseline-vae" -- vemx status

ids=$(docker exec "$container" sh -c 'id -un; grep -E "^Uid:" /proc/1/status')
if grep -q -x vemx <<<"$ids" && grep -q -E "^Uid:\s+$uid\s+$uid\s+$uid\s+$uid$" <<<"$ids"; then
  echo "ok   the server (pid 1) and docker exec run as vemx (uid $uid)"
else
  fail "not running as vemx uid $uid: $(tr '\n' ' ' <<<"$ids")"
fi
# No compiler, linker or build tool on PATH, no compiler or -dev package installed.
found=$(docker exec "$container" sh -c 'for t in gcc g++ cc c++ cpp clang clang++ ld as make cmake; do
  command -v "$t"; done; dpkg-query -W -f="\${Package}\n" | grep -E -- "-dev$|^(gcc|g\+\+|cpp|clang|binutils|build-essential)(-[0-9.]+)?$"')
[ -z "$found" ] && echo "ok   no compiler, build tool or -dev package in the image" ||
  fail "the image holds build tools: $(tr '\n' ' ' <<<"$found")"

# vemx-explore, what each task of a Slurm experiment runs (its binary beside vemx, the shipped checkpoints).
expect "vemx-explore runs an lstm-inference trial in the image (what a Slurm task runs)" 0 "lstm-inference seed 1: 0.5 min" -- \
  docker exec "$container" vemx-explore --world eight_rooms --condition lstm-inference --seed 1 --minutes 0.5 --out /tmp/explore

# (5) One short trial through the container's server, to its end: one minute of robot time.
if vemx --json trial start --world eight_rooms --condition lstm-inference --seed 1 --minutes 1 --watch \
     >"$work/watch.jsonl" 2>"$work/watch.err"; then
  trial=$(head -n 1 "$work/watch.jsonl" | /usr/bin/python3 -c 'import json, sys; print(json.load(sys.stdin)["trial_id"])')
  if grep -q '"state":"finished"' <(tail -n 1 "$work/watch.jsonl"); then
    echo "ok   trial $trial ran to its end: $(tail -n 1 "$work/watch.jsonl")"
  else
    fail "trial $trial did not finish: $(tail -n 1 "$work/watch.jsonl")"
  fi
  if vemx --json report "$trial" >"$work/report.json" 2>"$work/report.err"; then
    /usr/bin/python3 - "$work/report.json" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
s, series = report["summary"], report["time_series"]
ssim = [p["ssim"] for p in series if p.get("ssim") is not None]
problems = [name for name, ok in [
    ("end_reason time_limit", s["end_reason"] == "time_limit"),
    ("condition lstm-inference", s["condition"] == "lstm-inference"),
    ("world eight_rooms, seed 1", s["world"] == "eight_rooms" and s["seed"] == 1),
    ("60 s of robot time", abs(s["sim_time_s"] - 60) < 1e-6),
    ("a model id", len(s.get("model_id") or "") == 64),
    ("coverage > 0", s["coverage_m2"] > 0),
    ("a path > 0", s["path_length_m"] > 0),
    ("one sample a second", len(series) >= 60),
    ("SSIM in (0, 1] from the ConvLSTM", len(ssim) >= 50 and all(0 < v <= 1 for v in ssim)),
] if not ok]
if problems:
    print("FAIL report of %s: not %s; summary %s" % (sys.argv[1], ", ".join(problems), json.dumps(s)))
    sys.exit(1)
print("ok   report: %s, %.0f s robot time in %.1f s, coverage %.1f m2, path %.1f m, %d SSIM samples, mean %.3f" % (
    s["end_reason"], s["sim_time_s"], s["wall_time_s"], s["coverage_m2"], s["path_length_m"], len(ssim),
    sum(ssim) / len(ssim)))
PY
    [ $? -eq 0 ] || failures=$((failures + 1))
  else
    fail "vemx report $trial: $(cat "$work/report.err")"
  fi
else
  fail "vemx trial start --watch failed: $(tail -n 3 "$work/watch.err") $(tail -n 1 "$work/watch.jsonl")"
fi

# The image has no Python: `vemx experiment` says so before its first trial, and writes the figures' CSVs.
docker exec "$container" vemx --server 127.0.0.1:7878 --token-file /run/secrets/vemx_token experiment --conditions frontier --seeds 1 --minutes 0.1 --out /tmp/experiment \
  >"$work/experiment.out" 2>"$work/experiment.err"
experiment_rc=$?
first_line=$(head -n 1 "$work/experiment.err")
outputs=$(docker exec "$container" ls /tmp/experiment 2>/dev/null | tr '\n' ' ')
if [ "$experiment_rc" -eq 0 ] && grep -q "^vemx experiment: the figures need Python 3 with matplotlib" <<<"$first_line" &&
   grep -q "rooms.csv" <<<"$outputs" && ! grep -q "rooms.png" <<<"$outputs"; then
  echo "ok   vemx experiment in the image says at once: ${first_line:0:90}...; wrote $outputs"
else
  fail "vemx experiment in the image (exit $experiment_rc): first line '$first_line', wrote: $outputs $(tail -n 3 "$work/experiment.err")"
fi

# (6) The image's health check turns the container healthy (every 2 s here).
health=""
for _ in $(seq 60); do
  health=$(docker inspect -f '{{.State.Health.Status}}' "$container" 2>/dev/null)
  [ "$health" = healthy ] && break
  sleep 1
done
[ "$health" = healthy ] && echo "ok   the container's health check says healthy" ||
  fail "the container's health is '$health': $(docker inspect -f '{{json .State.Health}}' "$container" 2>/dev/null)"
echo "     container checks took $(elapsed "$started")"

# (7) The Debian package the build stage made (packaging/packaging.cmake), as a robot's computer takes it:
# lintian finds no error in it; installed with apt into a clean debian:12 container (--network host: apt fetches
# its dependencies from the Debian archive), the unit's own command line runs as the unit's user (systemd cannot
# run in the container), a trial runs through the installed CLI, and purging leaves nothing but the data.
started=$(date +%s)
deb_container=$(docker create "$build_image" true)
docker cp "$deb_container:/opt/vemx/deb/." "$work/deb" >/dev/null 2>&1
docker rm "$deb_container" >/dev/null
deb=$(ls "$work"/deb/vemx_*_amd64.deb 2>/dev/null | head -n 1)
if [ -z "$deb" ]; then
  fail "the build stage made no vemx_*_amd64.deb"
else
  echo "ok   the package: $(basename "$deb"), $(stat -c %s "$deb") bytes, $(dpkg-deb -c "$deb" | grep -vc '/$') files"
  dpkg-deb -c "$deb" | awk '{ print "       " $1, $3, $6 }' | grep -v '/$'
  dpkg-deb -f "$deb" Depends | fold -s -w 110 | sed 's/^/     Depends: /'
  if command -v lintian >/dev/null; then
    lintian --tag-display-limit 0 "$deb" >"$work/lintian.txt" 2>&1
    errors=$(grep -c '^E: ' "$work/lintian.txt")
    if [ "$errors" -eq 0 ]; then
      echo "ok   lintian: no error ($(grep -c '^W: ' "$work/lintian.txt") warnings, $(grep -c '^I: ' "$work/lintian.txt") notes)"
      sed 's/^/       /' "$work/lintian.txt"
    else
      fail "lintian: $errors errors"
      sed 's/^/    /' "$work/lintian.txt"
    fi
  else
    fail "no lintian (scripts/packages-tools.txt: run scripts/setup)"
  fi
  # What the container does, as root: install, run, purge; each check prints ok or FAIL.
  cat >"$work/deb/install_run_purge.sh" <<'SCRIPT'
set -u
failures=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; failures=$((failures + 1)); }
export DEBIAN_FRONTEND=noninteractive
apt-get update -q >/tmp/apt.log 2>&1 && apt-get install -y -q --no-install-recommends /deb/vemx_*_amd64.deb >>/tmp/apt.log 2>&1 ||
  { tail -n 20 /tmp/apt.log; echo "FAIL apt-get install of the package"; exit 1; }
ok "apt-get install ./$(basename /deb/vemx_*_amd64.deb): $(grep -c '^Setting up' /tmp/apt.log) packages set up"
for f in /usr/bin/vemx /usr/bin/vemx-server /usr/bin/vemx-explore /usr/share/vemx/models/baseline-convlstm.pt /usr/share/vemx/plot_experiment.py \
         /etc/vemx/server.yaml /lib/systemd/system/vemx-server.service /usr/share/doc/vemx/copyright; do
  [ -e "$f" ] || bad "$f is not installed"
done
getent passwd vemx >/dev/null && ok "the system user vemx: $(getent passwd vemx)" || bad "no user vemx"
[ "$(stat -c '%U %a' /var/lib/vemx)" = "vemx 750" ] && ok "/var/lib/vemx is vemx's, mode 750" || bad "/var/lib/vemx: $(stat -c '%U %a' /var/lib/vemx)"
[ "$(stat -c '%U:%G %a' /etc/vemx/token)" = "root:vemx 640" ] && ok "/etc/vemx/token: root:vemx 640" || bad "/etc/vemx/token: $(stat -c '%U:%G %a' /etc/vemx/token)"
# The conffile is the defaults: what the installed server prints with the data in /var/lib/vemx.
if diff <(vemx-server --data /var/lib/vemx --print-config) /etc/vemx/server.yaml >/tmp/conf.diff; then
  ok "/etc/vemx/server.yaml is what vemx-server --print-config prints (default_models $(grep '^default_models' /etc/vemx/server.yaml))"
else
  bad "/etc/vemx/server.yaml differs from the defaults: $(head -5 /tmp/conf.diff)"
fi
# The unit's command line as systemd would run it: its credential (the token, private to the service) in %d.
exec_start=$(sed -n 's/^ExecStart=//p' /lib/systemd/system/vemx-server.service)
credentials=/run/credentials/vemx-server.service
install -d -o vemx -m 0500 "$credentials" && install -o vemx -m 0400 /etc/vemx/token "$credentials/token"
sed -i 's/^listen: .*/listen: "127.0.0.1:0"/' /etc/vemx/server.yaml  # an admin's change: any free port of the host's loopback
command=${exec_start//%d/$credentials}
ok "the unit runs: $command (as $(sed -n 's/^User=//p' /lib/systemd/system/vemx-server.service))"
cd /var/lib/vemx
setpriv --reuid vemx --regid vemx --init-groups $command >/tmp/server.log 2>&1 &  # setpriv execs: $! is the server
server=$!
port=""
for _ in $(seq 200); do
  port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' /tmp/server.log)
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { cat /tmp/server.log; bad "the unit's server did not start"; exit 1; }
vemx() { /usr/bin/vemx --server "127.0.0.1:$port" --token-file /etc/vemx/token "$@"; }
vemx status | grep -q baseline-convlstm && ok "the installed server stored the shipped models" || bad "vemx status: $(vemx status 2>&1 | tail -3)"
if vemx --json trial start --world eight_rooms --condition lstm-inference --seed 1 --minutes 0.5 --watch >/tmp/watch.jsonl 2>/tmp/watch.err &&
   tail -n 1 /tmp/watch.jsonl | grep -q '"state":"finished"'; then
  ok "a trial through the installed CLI: $(tail -n 1 /tmp/watch.jsonl)"
else
  bad "the trial: $(tail -n 2 /tmp/watch.err) $(tail -n 1 /tmp/watch.jsonl)"
fi
ls /var/lib/vemx/trials.sqlite >/dev/null && ok "the data is in /var/lib/vemx: $(ls /var/lib/vemx | tr '\n' ' ')" || bad "no trials.sqlite in /var/lib/vemx"
kill -TERM "$server"
wait "$server"
server_rc=$?
[ "$server_rc" -eq 0 ] && ok "SIGTERM stops the unit's server cleanly" || bad "the server exited $server_rc on SIGTERM"
rm -rf "$credentials"  # as systemd does when the service stops
# Purge: the executables, shared data, documentation, unit, configuration, token and user go; the data stays.
apt-get purge -y -q vemx >/tmp/purge.log 2>&1 || { cat /tmp/purge.log; bad "apt-get purge vemx"; }
grep -q "/var/lib/vemx .* is kept" /tmp/purge.log && ok "purging says: $(grep 'is kept' /tmp/purge.log)" || bad "purging did not say that the data is kept"
left=$(find / -xdev \( -path /proc -o -path /sys -o -path /deb -o -path /var/lib/dpkg -o -path /var/cache -o -path /var/log -o -path /tmp \) -prune \
         -o -name '*vemx*' -print | grep -v '^/var/lib/vemx' | sort)
[ -z "$left" ] && ok "after purging nothing named vemx is left but /var/lib/vemx ($(ls /var/lib/vemx | wc -l) entries)" || bad "left after purging: $left"
getent passwd vemx >/dev/null && bad "the user vemx is still there" || ok "the user vemx is gone"
[ -s /var/lib/vemx/trials.sqlite ] && ok "the trials' data is kept" || bad "the data in /var/lib/vemx is gone"
exit "$failures"
SCRIPT
  deb_run="vemx-test-deb-$tag"
  docker run --name "$deb_run" --network host -v "$work/deb:/deb:ro" debian:12 bash /deb/install_run_purge.sh >"$work/deb.log" 2>&1
  deb_rc=$?
  docker rm -f -v "$deb_run" >/dev/null 2>&1
  sed 's/^/  /' "$work/deb.log"
  [ "$deb_rc" -eq 0 ] && echo "ok   the package installs, runs and purges in a clean debian:12 container in $(elapsed "$started")" ||
    fail "the package's install-run-purge in a clean debian:12 container ($deb_rc failures)"
fi

if [ "$failures" -ne 0 ]; then
  echo "the server's last log lines:"
  docker logs "$container" 2>&1 | tail -n 20 | sed 's/^/    /'
  echo "$failures failure(s)"
  exit 1
fi
