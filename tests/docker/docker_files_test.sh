#!/usr/bin/env bash
# docker/Dockerfile and docker/compose.yaml, checked without a Docker engine: the image installs exactly the
# package list of scripts/setup (scripts/packages.txt, through scripts/setup itself), compose.yaml parses
# (docker-compose 1.29's `config`), and it runs vemx-server with a health check, a restart policy, a data volume
# and the token as a secret, consistently with the Dockerfile. Usage: docker_files_test.sh REPOSITORY_ROOT
set -u
root=${1:?usage: docker_files_test.sh REPOSITORY_ROOT}
dockerfile="$root/docker/Dockerfile"
compose="$root/docker/compose.yaml"
packages="$root/scripts/packages.txt"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
. "$(dirname "$0")/../support/expect.sh"

python=/usr/bin/python3
if ! "$python" -c 'import yaml' 2>/dev/null; then
  fail "$python with the yaml module is needed (python3-yaml, in scripts/packages.txt: run scripts/setup)"
  exit 1
fi

# (a) The packages: scripts/setup installs exactly scripts/packages.txt. Run it with VEMX_SETUP_NO_BUILD=1, as
# the Dockerfile does, on a pretend bare machine: dpkg-query finds nothing, apt-get and sudo only log.
mkdir -p "$work/bin"
cat >"$work/bin/apt-get" <<'SH'
#!/bin/sh
echo "$*" >>"$VEMX_TEST_APT_LOG"
SH
printf '#!/bin/sh\nexit 1\n' >"$work/bin/dpkg-query"
printf '#!/bin/sh\nexec "$@"\n' >"$work/bin/sudo"
chmod +x "$work/bin/"*
VEMX_TEST_APT_LOG="$work/apt.log" VEMX_SETUP_NO_BUILD=1 PATH="$work/bin:$PATH" \
  bash "$root/scripts/setup" >"$work/setup.out" 2>&1
rc=$?
grep -v -E '^\s*(#|$)' "$packages" | sed 's/[[:space:]]*$//' | sort >"$work/listed"
grep '^install ' "$work/apt.log" 2>/dev/null | tr ' ' '\n' | grep -v -E '^(install|-.*|)$' | sort >"$work/installed"
if [ "$rc" -eq 0 ] && [ -s "$work/listed" ] && cmp -s "$work/listed" "$work/installed"; then
  echo "ok   scripts/setup installs exactly scripts/packages.txt ($(wc -l <"$work/listed") packages)"
else
  fail "scripts/setup (exit $rc) does not install exactly scripts/packages.txt:"
  diff "$work/listed" "$work/installed" | sed 's/^/    /'
  sed 's/^/    setup: /' "$work/setup.out"
fi
grep -q -- '--no-install-recommends' "$work/apt.log" 2>/dev/null \
  && echo "ok   scripts/setup installs with --no-install-recommends" \
  || fail "scripts/setup does not pass --no-install-recommends to apt-get install"
grep -q -x 'docker-compose' "$work/listed" \
  && echo "ok   scripts/packages.txt lists docker-compose (this test needs it)" \
  || fail "scripts/packages.txt does not list docker-compose"

# The Dockerfile: it copies scripts/packages.txt and scripts/setup, installs by running scripts/setup with
# VEMX_SETUP_NO_BUILD=1 (or by reading packages.txt), and installs nothing by any other means.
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

froms = [rest for word, rest in instructions if word == "FROM"]
if len(froms) == 1 and re.match(r"^debian:(12|bookworm)\b", froms[0]):
    ok("Dockerfile: FROM " + froms[0])
else:
    fail("Dockerfile: wants a single FROM debian:12 (bookworm), has %r" % froms)

def copies(name):
    for i, (word, rest) in enumerate(instructions):
        if word in ("COPY", "ADD"):
            sources = [s for s in shlex.split(rest) if not s.startswith("--")][:-1]
            if name in sources or any(s in (".", "./") for s in sources):
                return i
    return None

install_re = re.compile(r"\b(apt-get|apt|aptitude)\s+(?:-\S+\s+)*install\b(.*)")
other_re = re.compile(r"\b(dpkg\s+(?:-\S+\s+)*(-i|--install)\b|pip3?\s+install|python3?\s+-m\s+pip\s+install|curl|wget)\b")
setup_runs, list_runs = [], []
for i, (word, rest) in enumerate(instructions):
    if word != "RUN":
        continue
    for command in re.split(r"&&|\|\||;", rest):
        m = install_re.search(command)
        if m:
            # Package names must come from packages.txt (xargs or $(...)), never be written here.
            literal = [t for t in shlex.split(m.group(2), posix=True) if not t.startswith("-") and "$" not in t]
            if "packages.txt" in rest and not literal:
                list_runs.append(i)
            else:
                fail("Dockerfile: installs packages not read from scripts/packages.txt: " + command.strip())
        elif other_re.search(command):
            fail("Dockerfile: fetches or installs software outside scripts/packages.txt: " + command.strip())
        if re.search(r"\bscripts/setup\b", command) and "VEMX_SETUP_NO_BUILD=1" in command:
            setup_runs.append(i)
package_copy = copies("scripts/packages.txt")
setup_copy = copies("scripts/setup")
if package_copy is None:
    fail("Dockerfile: does not COPY scripts/packages.txt")
else:
    ok("Dockerfile: copies scripts/packages.txt")
installs = [i for i in setup_runs if setup_copy is not None and package_copy is not None and i > max(setup_copy, package_copy)]
installs += [i for i in list_runs if package_copy is not None and i > package_copy]
if installs:
    ok("Dockerfile: installs the packages from scripts/packages.txt (%s)" %
       ("VEMX_SETUP_NO_BUILD=1 scripts/setup" if setup_runs else "read from the list"))
else:
    fail("Dockerfile: no RUN installs scripts/packages.txt (VEMX_SETUP_NO_BUILD=1 scripts/setup) after copying it")
commands = [c.strip() for word, rest in instructions if word == "RUN" for c in re.split(r"&&|\|\||;", rest)]
if any(re.search(r"\brm\s+-\w*\s+/var/lib/apt/lists", c) for c in commands):
    ok("Dockerfile: cleans the apt lists")
else:
    fail("Dockerfile: does not remove /var/lib/apt/lists")
builds = [c for c in commands
          if (re.search(r"\bscripts/setup\b", c) and "VEMX_SETUP_NO_BUILD=1" not in c) or re.search(r"\bcmake\s+--build\b", c)]
if builds:
    ok("Dockerfile: builds (%s)" % builds[0])
else:
    fail("Dockerfile: does not build (scripts/setup or cmake --build)")

users = [rest for word, rest in instructions if word == "USER"]
if users and users[-1].split(":")[0] not in ("root", "0"):
    ok("Dockerfile: runs as the non-root user " + users[-1])
else:
    fail("Dockerfile: the last USER is not a non-root user: %r" % users)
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
