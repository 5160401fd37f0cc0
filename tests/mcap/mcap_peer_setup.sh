#!/usr/bin/env bash
# Installs the MCAP peer's packages (mcap_peer/package-lock.json: every version pinned, with its integrity
# hash) into DIR with `npm ci`, once: again only when the lock file changes (DIR/.installed-lock is the stamp).
# Usage: mcap_peer_setup.sh DIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)/mcap_peer
dir=$1
mkdir -p "$dir"
if [ -f "$dir/.installed-lock" ] && cmp -s "$here/package-lock.json" "$dir/.installed-lock" &&
  [ -d "$dir/node_modules/@mcap/core" ] && [ -d "$dir/node_modules/@mcap/nodejs" ] && [ -d "$dir/node_modules/@mcap/support" ]; then
  echo "ok   the MCAP peer's packages are installed in $dir"
  exit 0
fi
rm -f "$dir/.installed-lock"
cp "$here/package.json" "$here/package-lock.json" "$dir/"
(cd "$dir" && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error)
cp "$here/package-lock.json" "$dir/.installed-lock"
echo "ok   installed the MCAP peer's packages in $dir"
