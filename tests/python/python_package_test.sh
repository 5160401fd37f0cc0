#!/usr/bin/env bash
# The Python package (python/) as a researcher installs it: `pip install` into a virtual environment that uses
# Debian's setuptools and protobuf (no network, no build isolation); its committed vemx_pb2.py is what protoc
# makes of proto/vemx.proto; its pytest suite (python/tests: every request, the error codes, streams, files,
# the example) runs against a real vemx-server, importing the installed package.
# Usage: python_package_test.sh SOURCE_ROOT VEMX_SERVER GENERATED_PB2_DIR
set -u
root=$1 server_bin=$2 generated=$3
. "$(dirname "$0")/../support/expect.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export PYTHONDONTWRITEBYTECODE=1

cmp -s "$generated/vemx_pb2.py" "$root/python/vemx/vemx_pb2.py" &&
  echo "ok   python/vemx/vemx_pb2.py is what protoc makes of proto/vemx.proto" ||
  fail "python/vemx/vemx_pb2.py differs from protoc's output for proto/vemx.proto: copy $generated/vemx_pb2.py over it"
if ! /usr/bin/python3 -m venv --system-site-packages "$work/venv" >"$work/venv.log" 2>&1; then
  fail "python3 -m venv (python3-venv, in scripts/packages-tools.txt): $(tail -2 "$work/venv.log")"
  exit 1
fi
# From a copy: building in place would leave build/ and vemx.egg-info/ in the source tree.
cp -r "$root/python" "$work/source"
if "$work/venv/bin/python" -m pip install --no-index --no-build-isolation "$work/source" >"$work/pip.log" 2>&1; then
  echo "ok   pip install ./python: $(grep -o 'Successfully installed.*' "$work/pip.log")"
else
  fail "pip install ./python:"; tail -n 15 "$work/pip.log" | sed 's/^/    /'
  exit 1
fi
where=$(cd "$work" && "$work/venv/bin/python" -c 'import vemx; print(vemx.__file__, vemx.__version__)')
[[ "$where" == "$work/venv/lib/"*"/site-packages/vemx/__init__.py 0.1.0" ]] && echo "ok   import vemx: the installed $where" ||
  fail "import vemx found '$where', not the installed package"
(cd "$work" && VEMX_SERVER_BIN="$server_bin" "$work/venv/bin/python" -m pytest -q -p no:cacheprovider "$root/python/tests") >"$work/pytest.log" 2>&1
rc=$?
sed 's/^/    /' "$work/pytest.log" | tail -n 30
[ "$rc" -eq 0 ] && echo "ok   pytest python/tests: $(tail -n 1 "$work/pytest.log")" || fail "pytest python/tests (exit $rc)"
echo "$failures failure(s)"
[ "$failures" -eq 0 ]
