#!/usr/bin/env bash
# Every tracked C++ file is formatted as .clang-format says; lists the files that are not.
set -u
cd "$1"
mapfile -t files < <(git ls-files '*.cpp' '*.hpp')
bad=()
for f in "${files[@]}"; do
  clang-format --style=file --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if [ "${#bad[@]}" -gt 0 ]; then
  echo "not formatted (run: clang-format -i ${bad[*]}):"
  printf '  %s\n' "${bad[@]}"
  exit 1
fi
echo "ok   ${#files[@]} files formatted as .clang-format says"
