#!/usr/bin/env bash
# The plotting scripts run on the system's interpreter (/usr/bin/python3, Debian's matplotlib) even where a
# python3 without matplotlib comes first on PATH (pyenv, conda), give --help, and refuse a missing folder or
# file with exit 2.
set -u
scripts="$1"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
. "$(dirname "$0")/../support/expect.sh"

for s in plot_experiment.py plot_ssim_traces.py; do
  [ "$(head -1 "$scripts/$s")" = "#!/usr/bin/python3" ] && echo "ok   $s: #!/usr/bin/python3" || fail "$s starts with $(head -1 "$scripts/$s")"
done
# A python3 first on PATH that has no matplotlib, as a pyenv or conda one may be.
mkdir "$work/bin"
printf '#!/bin/sh\necho "ModuleNotFoundError: No module named '"'"'matplotlib'"'"'" >&2\nexit 1\n' >"$work/bin/python3"
chmod +x "$work/bin/python3"
export PATH="$work/bin:$PATH"

expect experiment-help 0 "usage: plot_experiment.py \[-h\] DIR" -- "$scripts/plot_experiment.py" --help
expect experiment-no-dir 2 "plot_experiment.py: error: DIR: no folder '$work/nowhere'" -- "$scripts/plot_experiment.py" "$work/nowhere"
expect experiment-no-args 2 "plot_experiment.py: error: the following arguments are required: DIR" -- "$scripts/plot_experiment.py"
mkdir "$work/empty"
expect experiment-not-an-experiment 2 "plot_experiment.py: error: DIR: '$work/empty' has no rooms.csv" -- "$scripts/plot_experiment.py" "$work/empty"
mkdir "$work/e"
printf 'condition,trials,anomaly_rooms,plain_rooms,anomaly_share,p_vs_frontier\nfrontier,2,1,3,0.25,\n' >"$work/e/rooms.csv"
expect experiment-draws 0 "$work/e/rooms.png" -- "$scripts/plot_experiment.py" "$work/e"
[ -s "$work/e/rooms.pdf" ] && echo "ok   rooms.pdf" || fail "no rooms.pdf"

expect traces-help 0 "usage: plot_ssim_traces.py" -- "$scripts/plot_ssim_traces.py" --help
expect traces-no-file 2 "plot_ssim_traces.py: error: $work/none.csv: no such file" -- "$scripts/plot_ssim_traces.py" --out "$work/t.png" "$work/none.csv=none"
printf 'window,ssim\n0,0.9\n1,0.8\n' >"$work/a.csv"
expect traces-no-label 2 "plot_ssim_traces.py: error: '$work/a.csv' is not CSV=LABEL" -- "$scripts/plot_ssim_traces.py" --out "$work/t.png" "$work/a.csv"
expect traces-draws 0 "" -- "$scripts/plot_ssim_traces.py" --out "$work/t.png" "$work/a.csv=a"
[ -s "$work/t.png" ] && echo "ok   t.png" || fail "no t.png"

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
