#!/usr/bin/env bash
# run_fuzzer.sh FUZZER TARGET PB2_DIR REPO [SECONDS]: runs one libFuzzer target on a fresh copy of its seed
# corpus (make_corpus.py) for SECONDS (default 10); any crash, leak, sanitizer report or timeout fails, and
# libFuzzer leaves the input that did it in the working directory (fuzz-TARGET-crash-*, -leak-*, -timeout-*).
set -euo pipefail
fuzzer=$1 target=$2 pb2=$3 repo=$4 seconds=${5:-10}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
/usr/bin/python3 "$(dirname "$0")/make_corpus.py" "$pb2" "$repo" "$work/seeds"
mkdir -p "$work/corpus"
cp "$work/seeds/$target"/* "$work/corpus/"
artifacts="$PWD/fuzz-$target-"
cd "$work"
"$fuzzer" -artifact_prefix="$artifacts" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 -print_final_stats=1 "$work/corpus" 2>&1 | tail -25
