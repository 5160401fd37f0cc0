#!/usr/bin/env bash
# `cmake --install` (packaging/packaging.cmake) into a staging folder, as the Debian package is made: exactly the
# files the package holds, each where the FHS puts it; the installed programs find their shared data beside
# their own bin/ (not in the source or build tree, and still after the tree is moved); the configuration is what
# the installed server prints; the installed vemx-explore runs a trial on the installed default model.
# (tests/docker/docker_image_test.sh installs the package itself into a clean Debian 12 container.)
# Usage: install_test.sh BUILD_DIR
set -u
build=$1
. "$(dirname "$0")/../support/expect.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$build/CMakeCache.txt")
stage=$work/stage
if ! DESTDIR=$stage cmake --install "$build" >"$work/install.log" 2>&1; then
  fail "cmake --install: $(tail -3 "$work/install.log")"
  exit 1
fi
etc=/etc unit_dir=/lib/systemd/system
[ "$prefix" = /usr ] || etc=$prefix/etc unit_dir=$prefix/lib/systemd/system
(cd "$stage" && find . -type f | sed 's|^\.||' | sort) >"$work/files"
sort >"$work/expected" <<LIST
$prefix/bin/vemx
$prefix/bin/vemx-explore
$prefix/bin/vemx-memory
$prefix/bin/vemx-server
$prefix/bin/vemx-sim
$prefix/bin/vemx-train
$prefix/share/vemx/models/baseline-convlstm.pt
$prefix/share/vemx/models/baseline-convlstm.pt.json
$prefix/share/vemx/models/baseline-vae.pt
$prefix/share/vemx/models/baseline-vae.pt.json
$prefix/share/vemx/plot_experiment.py
$prefix/share/doc/vemx/README.md
$prefix/share/doc/vemx/PROTOCOL.md
$prefix/share/doc/vemx/report.schema.json
$prefix/share/doc/vemx/copyright
$prefix/share/doc/vemx/changelog.gz
$etc/vemx/server.yaml
$unit_dir/vemx-server.service
LIST
if cmp -s "$work/expected" "$work/files"; then
  echo "ok   cmake --install (prefix $prefix) installs the $(wc -l <"$work/files") files the package holds"
else
  fail "cmake --install installs other files than expected:"
  diff "$work/expected" "$work/files" | sed 's/^/    /'
fi
cmp -s "$(dirname "$0")/../../model_store/defaults/baseline-convlstm.pt" "$stage$prefix/share/vemx/models/baseline-convlstm.pt" &&
  echo "ok   the default models are the shipped ones" || fail "the installed baseline-convlstm.pt is not the shipped one"

# The installed server's default models are the installed ones, and follow the tree when it moves.
models_of() { "$1/bin/vemx-server" --print-config | sed -n 's/^default_models: "\(.*\)"$/\1/p'; }
expect_models=$stage$prefix/share/vemx/models
[ "$(models_of "$stage$prefix")" = "$expect_models" ] && echo "ok   the installed vemx-server's default_models: the installed $expect_models" ||
  fail "the installed vemx-server's default_models: '$(models_of "$stage$prefix")', not $expect_models"
mkdir -p "$work/moved" && cp -a "$stage$prefix/." "$work/moved/"
[ "$(models_of "$work/moved")" = "$work/moved/share/vemx/models" ] && echo "ok   moved elsewhere, it finds them there" ||
  fail "moved to $work/moved, vemx-server's default_models: '$(models_of "$work/moved")'"
# The configuration: every field with its default, the data in /var/lib/vemx, the models where the package puts them.
"$stage$prefix/bin/vemx-server" --data /var/lib/vemx --print-config | sed "s|$stage||" >"$work/defaults.yaml"
if diff "$work/defaults.yaml" "$stage$etc/vemx/server.yaml" >"$work/conf.diff"; then
  echo "ok   $etc/vemx/server.yaml is what the installed vemx-server --print-config prints with --data /var/lib/vemx"
else
  fail "$etc/vemx/server.yaml is not the installed server's defaults:"; sed 's/^/    /' "$work/conf.diff"
fi
unit=$stage$unit_dir/vemx-server.service
grep -q "^ExecStart=$prefix/bin/vemx-server --config $etc/vemx/server.yaml --token-file %d/token$" "$unit" &&
  grep -q "^LoadCredential=token:$etc/vemx/token$" "$unit" &&
  echo "ok   the unit runs $prefix/bin/vemx-server with $etc/vemx/server.yaml and the token $etc/vemx/token as its credential" ||
  fail "the unit's ExecStart and LoadCredential: $(grep -E '^(ExecStart|LoadCredential)' "$unit" | tr '\n' ' ')"
grep -q "@" "$unit" && fail "the unit holds an unreplaced @VARIABLE@: $(grep '@' "$unit")"

# The moved vemx-explore, on the default model it finds beside itself (the shipped convlstm's id in its report).
shipped_id=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['id'])" "$work/moved/share/vemx/models/baseline-convlstm.pt.json")
expect "the moved vemx-explore runs lstm-inference on the installed default model" 0 "lstm-inference seed 1: 0.1 min" -- \
  "$work/moved/bin/vemx-explore" --world eight_rooms --condition lstm-inference --seed 1 --minutes 0.1 --out "$work/explore"
model_id=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['summary']['model_id'])" "$work/explore/report.json" 2>/dev/null)
[ -n "$shipped_id" ] && [ "$model_id" = "$shipped_id" ] && echo "ok   its report names the installed model ${model_id:0:12}" ||
  fail "its report's model_id '$model_id' is not the installed model's '$shipped_id'"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
