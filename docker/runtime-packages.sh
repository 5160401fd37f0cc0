#!/usr/bin/env bash
# Prints the Debian packages the given executables need at run time, one per line: the packages that own every
# shared library `ldd` resolves for them, plus docker/dlopen-packages.txt (libraries loaded with dlopen).
# docker/Dockerfile runs it in its build stage and installs exactly this list in the runtime stage.
# Usage: runtime-packages.sh EXECUTABLE...   Fails if a library is missing or no installed package owns it.
set -euo pipefail
dlopen_list="$(dirname "$0")/dlopen-packages.txt"

# dpkg records a file under the path its package ships it at; ldd may print it through a symlink (libfoo.so.1
# made by ldconfig, an /etc/alternatives link such as libblas.so.3) or with or without the /usr prefix (merged
# /usr), so both the printed and the resolved path are tried, each in both spellings.
owner_of() {
  local lib=$1 real p owner
  real=$(readlink -f "$lib")
  for p in "$real" "$lib" "${real#/usr}" "${lib#/usr}" "/usr${real}" "/usr${lib}"; do
    owner=$(dpkg-query -S "$p" 2>/dev/null | head -n 1 | cut -d: -f1) || true
    if [ -n "$owner" ]; then echo "$owner"; return 0; fi
  done
  echo "runtime-packages.sh: no installed package owns $lib ($real)" >&2
  return 1
}

libraries=$(ldd "$@")
if grep -q 'not found' <<<"$libraries"; then
  echo "runtime-packages.sh: unresolved libraries:" >&2
  grep 'not found' <<<"$libraries" >&2
  exit 1
fi
{
  # "libfoo.so.1 => /path (0x...)" and the loader's own "/lib64/ld-linux-x86-64.so.2 (0x...)"; not linux-vdso,
  # nor the "EXECUTABLE:" line ldd heads each executable's list with.
  awk '$2 == "=>" && $3 ~ /^\// { print $3 } $1 ~ /^\// && $2 ~ /^\(0x/ { print $1 }' <<<"$libraries" | sort -u |
    while read -r lib; do owner_of "$lib"; done
  grep -v -E '^\s*(#|$)' "$dlopen_list" | while read -r package; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" ||
      { echo "runtime-packages.sh: $package ($dlopen_list) is not installed" >&2; exit 1; }
    echo "$package"
  done
} | sort -u
