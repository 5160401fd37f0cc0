#!/usr/bin/env bash
# docker/Dockerfile and docker/compose.yaml, checked without a Docker engine: scripts/setup installs exactly
# its package lists (scripts/packages.txt, the build's, and scripts/packages-tools.txt, the tests' and scripts'),
# the image's build stage installs exactly the build's list (through scripts/setup itself) and makes the Debian
# package, and its runtime stage installs only that package (apt resolves what it depends on, no compiler), as a
# non-root user; compose.yaml parses (docker-compose 1.29's `config`), and it runs vemx-server with a health
# check, a restart policy, a data volume and the token as a secret, consistently with the Dockerfile.
# tests/docker/docker_image_test.sh builds and runs the image where an engine can start.
# Usage: docker_files_test.sh REPOSITORY_ROOT
set -u
root=${1:?usage: docker_files_test.sh REPOSITORY_ROOT}
dockerfile="$root/docker/Dockerfile"
compose="$root/docker/compose.yaml"
packages="$root/scripts/packages.txt"
tools="$root/scripts/packages-tools.txt"
packaging="$root/packaging/packaging.cmake"
. "$(dirname "$0")/../support/cli_test_lib.sh"

python=/usr/bin/python3
if ! "$python" -c 'import yaml' 2>/dev/null; then
  fail "$python with the yaml module is needed (python3-yaml, in scripts/packages-tools.txt: run scripts/setup)"
  exit 1
fi

# (a) The packages: scripts/setup installs exactly scripts/packages.txt and scripts/packages-tools.txt, and with
# VEMX_SETUP_TOOLS=0 (the Dockerfile's build stage) exactly scripts/packages.txt. Run it with
# VEMX_SETUP_NO_BUILD=1, as the Dockerfile does, on a pretend bare machine: dpkg-query finds nothing, apt-get and
# sudo only log.
mkdir -p "$work/bin"
cat >"$work/bin/apt-get" <<'SH'
#!/bin/sh
echo "$*" >>"$VEMX_TEST_APT_LOG"
SH
printf '#!/bin/sh\nexit 1\n' >"$work/bin/dpkg-query"
printf '#!/bin/sh\nexec "$@"\n' >"$work/bin/sudo"
chmod +x "$work/bin/"*
listed() { grep -h -v -E '^\s*(#|$)' "$@" | sed 's/[[:space:]]*$//' | sort; }
listed "$packages" >"$work/build-listed"
listed "$tools" >"$work/tools-listed"
listed "$packages" "$tools" >"$work/listed"
for mode in all build; do
  tools_switch=1 want="$work/listed" what="scripts/packages.txt and scripts/packages-tools.txt"
  [ "$mode" = build ] && tools_switch=0 want="$work/build-listed" what="scripts/packages.txt (VEMX_SETUP_TOOLS=0)"
  rm -f "$work/apt.log"
  VEMX_TEST_APT_LOG="$work/apt.log" VEMX_SETUP_NO_BUILD=1 VEMX_SETUP_TOOLS=$tools_switch PATH="$work/bin:$PATH" \
    bash "$root/scripts/setup" >"$work/setup.out" 2>&1
  rc=$?
  grep '^install ' "$work/apt.log" 2>/dev/null | tr ' ' '\n' | grep -v -E '^(install|-.*|)$' | sort >"$work/installed"
  if [ "$rc" -eq 0 ] && [ -s "$want" ] && cmp -s "$want" "$work/installed"; then
    echo "ok   scripts/setup installs exactly $what ($(wc -l <"$want") packages)"
  else
    fail "scripts/setup (exit $rc) does not install exactly $what:"
    diff "$want" "$work/installed" | sed 's/^/    /'
    sed 's/^/    setup: /' "$work/setup.out"
  fi
  grep -q -- '--no-install-recommends' "$work/apt.log" 2>/dev/null \
    && echo "ok   scripts/setup installs with --no-install-recommends ($mode)" \
    || fail "scripts/setup does not pass --no-install-recommends to apt-get install ($mode)"
done
both=$(comm -12 "$work/build-listed" "$work/tools-listed")
[ -z "$both" ] && echo "ok   scripts/packages.txt and scripts/packages-tools.txt share no package" ||
  fail "listed in both scripts/packages.txt and scripts/packages-tools.txt: $(echo $both)"
for p in docker-compose docker.io mmdebstrap; do
  grep -q -x "$p" "$work/tools-listed" \
    && echo "ok   scripts/packages-tools.txt lists $p (the docker tests need it)" \
    || fail "scripts/packages-tools.txt does not list $p"
done
# What only the tests use stays out of the build's list, which the image's build stage installs.
test_only=$(grep -x -E 'docker-compose|docker\.io|mmdebstrap|python3(-.*)?|clang-format|clang-[0-9]+|libclang-rt-.*|openssl|git' \
  "$work/build-listed")
[ -z "$test_only" ] && echo "ok   scripts/packages.txt lists no test-only tool" ||
  fail "scripts/packages.txt lists test-only tools (they belong in scripts/packages-tools.txt): $(echo $test_only)"
# The package's Depends beyond its shared libraries (packaging/packaging.cmake: adduser, and the libraries libEGL
# loads with dlopen) are runtime packages the build stage has too, and no -dev package.
sed -n 's/^set(CPACK_DEBIAN_PACKAGE_DEPENDS "\(.*\)")$/\1/p' "$packaging" | tr ',' '\n' | sed 's/^ *//; s/ .*//' | grep -v -x adduser | sort >"$work/depends"
outside=$(comm -23 "$work/depends" "$work/build-listed")
if [ -s "$work/depends" ] && [ -z "$outside" ] && ! grep -q -E -- '-dev$' "$work/depends"; then
  echo "ok   the package's own Depends ($(echo $(cat "$work/depends"))) are in scripts/packages.txt, no -dev package"
else
  fail "packaging/packaging.cmake's CPACK_DEBIAN_PACKAGE_DEPENDS must be runtime packages of scripts/packages.txt: $(echo $(cat "$work/depends"))"
fi

# The Dockerfile: two stages on debian:12. The build stage copies scripts/packages.txt and scripts/setup,
# installs by running scripts/setup with VEMX_SETUP_NO_BUILD=1 VEMX_SETUP_TOOLS=0 (or by reading packages.txt),
# builds, and makes the Debian package (cpack -G DEB); the runtime stage installs only that package (copied
# from the build stage), builds nothing, and runs as a non-root user. No stage
# installs anything by any other means.
"$python" - "$dockerfile" <<'PY'
import re, shlex, sys
path = sys.argv[1]
failures = 0
def ok(msg): print("ok   " + msg)
def fail(msg):
    global failures
    print("FAIL " + msg); failures += 1

# Instructions: comments dropped, backslash continuations joined.
instructions, current = [], ""
for line in open(path, encoding="utf-8"):
    stripped = line.strip()
    if not current and (not stripped or stripped.startswith("#")):
        continue
    if current and stripped.startswith("#"):
        continue
    if stripped.endswith("\\"):
        current += stripped[:-1] + " "
        continue
    current += stripped
    word, _, rest = current.partition(" ")
    instructions.append((word.upper(), rest.strip()))
    current = ""

# Stages: each FROM starts one.
stages = []
for word, rest in instructions:
    if word == "FROM":
        words = rest.split()
        name = words[2] if len(words) >= 3 and words[1].upper() == "AS" else None
        stages.append({"from": words[0] if words else "", "name": name, "instructions": []})
    elif stages:
        stages[-1]["instructions"].append((word, rest))
if len(stages) >= 2 and all(re.match(r"^debian:(12|bookworm)$", s["from"]) for s in stages):
    ok("Dockerfile: %d stages, each FROM debian:12 (%s)" % (len(stages), ", ".join(str(s["name"]) for s in stages)))
else:
    fail("Dockerfile: wants a build stage and a runtime stage, each FROM debian:12 (bookworm), has %r" %
         [s["from"] for s in stages])
    sys.exit(1)
build, runtime = stages[0], stages[-1]
if not build["name"]:
    fail("Dockerfile: the build stage has no name (FROM debian:12 AS NAME)")
    sys.exit(1)

def commands(stage):
    return [c.strip() for word, rest in stage["instructions"] if word == "RUN" for c in re.split(r"&&|\|\||;", rest)]

def copies(stage, name):
    for i, (word, rest) in enumerate(stage["instructions"]):
        if word in ("COPY", "ADD") and not rest.startswith("--from"):
            sources = [s for s in shlex.split(rest) if not s.startswith("--")][:-1]
            if name in sources or any(s in (".", "./") for s in sources):
                return i
    return None

install_re = re.compile(r"\b(apt-get|apt|aptitude)\s+(?:-\S+\s+)*install\b(.*)")
other_re = re.compile(r"\b(dpkg\s+(?:-\S+\s+)*(-i|--install)\b|pip3?\s+install|python3?\s+-m\s+pip\s+install|curl|wget)\b")
compiler_re = re.compile(r"\b(cmake|make|ninja|gcc|g\+\+|cc|c\+\+|clang(\+\+)?(-\d+)?)\b|scripts/setup")


def install_literals(command):
    """The package names an apt install command writes out itself (not read from a list), or None when the
    command installs nothing."""
    m = install_re.search(command)
    if not m:
        return None
    return [t for t in shlex.split(m.group(2), posix=True) if not t.startswith("-") and "$" not in t]


# The build stage.
setup_runs, list_runs = [], []
for i, (word, rest) in enumerate(build["instructions"]):
    if word != "RUN":
        continue
    for command in re.split(r"&&|\|\||;", rest):
        literal = install_literals(command)
        if literal is not None:
            # Package names must come from packages.txt (xargs or $(...)), never be written here.
            if "packages.txt" in rest and "packages-tools.txt" not in rest and not literal:
                list_runs.append(i)
            else:
                fail("Dockerfile build stage: installs packages not read from scripts/packages.txt: " + command.strip())
        elif other_re.search(command):
            fail("Dockerfile build stage: fetches or installs software outside scripts/packages.txt: " + command.strip())
        if re.search(r"\bscripts/setup\b", command) and "VEMX_SETUP_NO_BUILD=1" in command:
            if "VEMX_SETUP_TOOLS=0" in command:
                setup_runs.append(i)
            else:
                fail("Dockerfile build stage: scripts/setup without VEMX_SETUP_TOOLS=0 installs the test tools too: " +
                     command.strip())
package_copy = copies(build, "scripts/packages.txt")
setup_copy = copies(build, "scripts/setup")
if package_copy is None:
    fail("Dockerfile: does not COPY scripts/packages.txt")
else:
    ok("Dockerfile: copies scripts/packages.txt")
installs = [i for i in setup_runs if setup_copy is not None and package_copy is not None and i > max(setup_copy, package_copy)]
installs += [i for i in list_runs if package_copy is not None and i > package_copy]
if installs:
    ok("Dockerfile: installs the packages from scripts/packages.txt (%s)" %
       ("VEMX_SETUP_NO_BUILD=1 VEMX_SETUP_TOOLS=0 scripts/setup" if setup_runs else "read from the list"))
else:
    fail("Dockerfile: no RUN installs scripts/packages.txt (VEMX_SETUP_NO_BUILD=1 VEMX_SETUP_TOOLS=0 scripts/setup) "
         "after copying it")
if any(re.search(r"\brm\s+-\w*\s+/var/lib/apt/lists", c) for c in commands(build)):
    ok("Dockerfile: cleans the apt lists (build stage)")
else:
    fail("Dockerfile: does not remove /var/lib/apt/lists (build stage)")
builds = [c for c in commands(build)
          if (re.search(r"\bscripts/setup\b", c) and "VEMX_SETUP_NO_BUILD=1" not in c) or re.search(r"\bcmake\s+--build\b", c)]
if builds:
    ok("Dockerfile: builds (%s)" % builds[0])
else:
    fail("Dockerfile: does not build (scripts/setup or cmake --build)")
if any(re.search(r"\bcpack\s+(?:-\S+\s+)*-G\s+DEB\b", c) for c in commands(build)):
    ok("Dockerfile: the build stage makes the Debian package (cpack -G DEB)")
else:
    fail("Dockerfile: the build stage does not make the Debian package (cpack -G DEB)")

# The runtime stage: installs the package copied from the build stage and nothing else, copies from the build
# stage only.
runtime_installs = 0
copied = [shlex.split(rest)[-1] for word, rest in runtime["instructions"] if word == "COPY" and rest.startswith("--from")]
for word, rest in runtime["instructions"]:
    if word in ("COPY", "ADD"):
        m = re.match(r"--from=(\S+)\s", rest)
        if not m or m.group(1) != build["name"]:
            fail("Dockerfile runtime stage: copies from outside the build stage: %s %s" % (word, rest))
    if word != "RUN":
        continue
    for command in re.split(r"&&|\|\||;", rest):
        literal = install_literals(command)
        if literal is not None:
            debs = [t for t in literal if t.endswith(".deb")]
            from_build = len(debs) == 1 and len(literal) == 1 and any(debs[0].startswith(c) for c in copied)
            if from_build and "--no-install-recommends" in command:
                runtime_installs += 1
            else:
                fail("Dockerfile runtime stage: installs other than the build stage's package with --no-install-recommends: " +
                     command.strip())
        elif other_re.search(command):
            fail("Dockerfile runtime stage: fetches or installs software: " + command.strip())
        if compiler_re.search(command):
            fail("Dockerfile runtime stage: builds or runs a build tool: " + command.strip())
if runtime_installs == 1:
    ok("Dockerfile runtime stage: installs only the build stage's package (--no-install-recommends)")
else:
    fail("Dockerfile runtime stage: wants one apt-get install of the package copied from the build stage (has %d)" % runtime_installs)
if any(re.search(r"\brm\s+-\w*\s+/var/lib/apt/lists", c) for c in commands(runtime)):
    ok("Dockerfile: cleans the apt lists (runtime stage)")
else:
    fail("Dockerfile: does not remove /var/lib/apt/lists (runtime stage)")

users = [rest for word, rest in runtime["instructions"] if word == "USER"]
if users and users[-1].split(":")[0] not in ("root", "0"):
    ok("Dockerfile: runs as the non-root user " + users[-1])
else:
    fail("Dockerfile: the last USER of the runtime stage is not a non-root user: %r" % users)
sys.exit(min(failures, 100))
PY
failures=$((failures + $?))

# (b) compose.yaml parses. docker-compose 1.29 (Debian 12's package) validates it against the compose file
# schema without an engine; scripts/setup installs it.
if ! command -v docker-compose >/dev/null; then
  fail "docker-compose is not installed (it is in scripts/packages.txt: run scripts/setup); cannot check $compose"
  echo "$failures failure(s)"
  exit 1
fi
expect "docker-compose config -q" 0 "" -- docker-compose -f "$compose" config -q
if ! docker-compose -f "$compose" config >"$work/config.yaml" 2>"$work/config.err"; then
  fail "docker-compose config gives no resolved file; not checking what it runs"
  echo "$failures failure(s)"
  exit 1
fi
if docker compose version >/dev/null 2>&1; then
  expect "docker compose (v2) config -q" 0 "" -- docker compose -f "$compose" config -q
fi

# (c) What the resolved file runs, checked against the Dockerfile: vemx-server built from docker/Dockerfile,
# the health check through `vemx ... status`, a restart policy, the data directory on a named volume, the token
# as a secret at the path vemx-server reads, the port published on loopback only.
"$python" - "$work/config.yaml" "$dockerfile" <<'PY'
import json, re, sys, yaml
config_path, dockerfile_path = sys.argv[1], sys.argv[2]
failures = 0
def ok(msg): print("ok   " + msg)
def fail(msg):
    global failures
    print("FAIL " + msg); failures += 1
def check(cond, msg, detail=""):
    ok(msg) if cond else fail(msg + (": " + detail if detail else ""))

try:
    config = yaml.safe_load(open(config_path, encoding="utf-8")) or {}
except Exception as e:
    print("FAIL compose config output is not YAML: %s" % e); sys.exit(1)
text = open(dockerfile_path, encoding="utf-8").read().replace("\\\n", " ")
# What the image runs is the last stage's: its ENTRYPOINT, VOLUME and EXPOSE.
stage_starts = [m.start() for m in re.finditer(r"^\s*FROM\s", text, re.M | re.I)]
text = text[stage_starts[-1]:] if stage_starts else text
def instruction(word):
    return [m.group(1).strip() for m in re.finditer(r"^\s*%s\s+(.*)$" % word, text, re.M | re.I)]
def json_or_words(s):
    try:
        v = json.loads(s)
        return v if isinstance(v, list) else [v]
    except ValueError:
        return s.split()
entrypoint = json_or_words(instruction("ENTRYPOINT")[-1]) if instruction("ENTRYPOINT") else []
def flag(args, name):
    return args[args.index(name) + 1] if name in args[:-1] else None

service = (config.get("services") or {}).get("vemx-server")
if not isinstance(service, dict):
    print("FAIL compose: no service vemx-server"); sys.exit(1)
ok("compose: service vemx-server")
# What the container runs: compose's entrypoint/command, where set, replace the Dockerfile's.
if isinstance(service.get("entrypoint"), list):
    entrypoint = service["entrypoint"]
command = entrypoint + (service["command"] if isinstance(service.get("command"), list) else [])
check(bool(command) and command[0].endswith("vemx-server"), "Dockerfile: ENTRYPOINT runs vemx-server", repr(command))

build = service.get("build") or {}
check(isinstance(build, dict) and build.get("dockerfile") == "docker/Dockerfile", "compose: built with docker/Dockerfile", repr(build))

health = service.get("healthcheck") or {}
test = health.get("test")
words = " ".join(test) if isinstance(test, list) else str(test or "")
check(bool(re.search(r"\bvemx\b.*\sstatus\b", words)) and not health.get("disable"),
      "compose: healthcheck runs `vemx ... status`", repr(test))
missing = [k for k in ("interval", "timeout", "retries", "start_period") if k not in health]
check(not missing, "compose: healthcheck has interval, timeout, retries and start_period", "missing %s" % missing)

restart = service.get("restart")
check(restart in ("always", "unless-stopped", "on-failure") or str(restart).startswith("on-failure:"),
      "compose: restart policy %s" % restart)

# The data directory: --data in the ENTRYPOINT, a VOLUME in the Dockerfile, a named volume in compose.
data = flag(command, "--data")
declared = set()
for v in instruction("VOLUME"):
    declared.update(json_or_words(v))
check(data is not None and data in declared, "Dockerfile: VOLUME %s is vemx-server's --data" % data, "VOLUME %s" % sorted(declared))
top_volumes = config.get("volumes") or {}
named = []
for v in service.get("volumes") or []:
    if isinstance(v, str):
        source, _, rest = v.partition(":")
        target = rest.split(":")[0]
    else:
        source, target = v.get("source"), v.get("target")
    if target == data and source in top_volumes:
        named.append(source)
check(bool(named), "compose: named volume %s holds the data directory %s" % (",".join(named), data),
      "service volumes %r, top-level %r" % (service.get("volumes"), list(top_volumes)))

# The token: a secret read from a file, mounted where --token-file points.
token_file = flag(command, "--token-file")
top_secrets = config.get("secrets") or {}
found = []
for s in service.get("secrets") or []:
    source = s if isinstance(s, str) else s.get("source")
    target = source if isinstance(s, str) else (s.get("target") or source)
    target = target if target.startswith("/") else "/run/secrets/" + target
    if target == token_file and isinstance(top_secrets.get(source), dict) and top_secrets[source].get("file"):
        found.append(source)
check(bool(found), "compose: secret %s from a file is vemx-server's --token-file %s" % (",".join(found), token_file),
      "service secrets %r, top-level %r" % (service.get("secrets"), top_secrets))
check(token_file is not None and token_file in words, "compose: the healthcheck reads the same token file")

# The port: --listen on every interface in the container, published on the host's loopback only.
listen = flag(command, "--listen") or ""
port = listen.rpartition(":")[2]
check(listen.startswith("0.0.0.0:") and port in " ".join(instruction("EXPOSE")).replace("/tcp", "").split(),
      "Dockerfile: listens on %s and EXPOSEs it" % listen)
# Off loopback without TLS vemx-server starts only with --insecure: right while the port is published on
# the host's loopback alone (checked below), and the container would not start without it.
check("--insecure" in command or ("--tls-cert" in command and "--tls-key" in command),
      "Dockerfile: --insecure (or --tls-cert and --tls-key) for a listen address off loopback", repr(command))
ports = [str(p) if not isinstance(p, dict) else "%s:%s:%s" % (p.get("host_ip", ""), p.get("published"), p.get("target"))
         for p in service.get("ports") or []]
check(bool(ports) and all(p.startswith("127.0.0.1:") and p.split("/")[0].endswith(":" + port) for p in ports),
      "compose: port %s published on 127.0.0.1 only" % port, repr(ports))
sys.exit(min(failures, 100))
PY
failures=$((failures + $?))

[ "$failures" -eq 0 ] || { echo "$failures failure(s)"; exit 1; }
