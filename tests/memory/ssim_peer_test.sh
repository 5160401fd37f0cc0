#!/usr/bin/env bash
# SSIM against its peer: Debian's python3-skimage 0.19.3 (the paper's version) on random images and on
# rendered camera frames, both modes, within 1e-4. Bad input exits 2.
set -u
memory="$1"
sim="$2"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failures=0

/usr/bin/python3 - "$work" <<'PY'
import sys
import numpy as np
from skimage import io
rng = np.random.default_rng(7)
d = sys.argv[1]
a = rng.integers(0, 256, (64, 64), dtype=np.uint8)
noise = rng.normal(0, 25, (64, 64))
b = np.clip(a.astype(float) + noise, 0, 255).astype(np.uint8)
c = rng.integers(0, 256, (48, 80), dtype=np.uint8)
smooth = np.tile(np.linspace(0, 255, 80, dtype=np.uint8), (48, 1))
io.imsave(f"{d}/a.png", a, check_contrast=False)
io.imsave(f"{d}/b.png", b, check_contrast=False)
io.imsave(f"{d}/c.png", c, check_contrast=False)
io.imsave(f"{d}/smooth.png", smooth, check_contrast=False)
io.imsave(f"{d}/odd.png", rng.integers(0, 256, (6, 30), dtype=np.uint8), check_contrast=False)
PY
"$sim" render --world eight_rooms --pose 2.5,6.5,1.5708 --out "$work/trees.png" >/dev/null
"$sim" render --world eight_rooms --pose 2.5,6.5,1.4 --out "$work/trees_turned.png" >/dev/null
"$sim" render --world eight_rooms --pose -2.5,6.5,1.5708 --out "$work/plain.png" >/dev/null
"$sim" render --world eight_rooms --pose -5.6,2.5,3.1416 --size 128 --out "$work/people.png" >/dev/null
"$sim" render --world eight_rooms --pose -5.6,2.6,3.0 --size 128 --out "$work/people_moved.png" >/dev/null

pairs="a.png:b.png a.png:a.png c.png:smooth.png trees.png:trees_turned.png trees.png:plain.png people.png:people_moved.png"
for pair in $pairs; do
  x="$work/${pair%%:*}"
  y="$work/${pair##*:}"
  for mode in gaussian skimage; do
    ours=$("$memory" ssim "$x" "$y" --mode "$mode")
    peer=$(/usr/bin/python3 - "$x" "$y" "$mode" <<'PY'
import sys
from skimage import io
from skimage.metrics import structural_similarity
a = io.imread(sys.argv[1]).astype(float) / 255.0
b = io.imread(sys.argv[2]).astype(float) / 255.0
if sys.argv[3] == "skimage":
    print(structural_similarity(a, b, data_range=1))
else:
    print(structural_similarity(a, b, data_range=1, gaussian_weights=True, sigma=1.5, use_sample_covariance=False))
PY
)
    if /usr/bin/python3 -c "import sys; sys.exit(0 if abs(float('$ours') - float('$peer')) <= 1e-4 else 1)"; then
      echo "ok   $mode ${pair}: $ours (scikit-image $peer)"
    else
      echo "FAIL $mode ${pair}: $ours, scikit-image says $peer"
      failures=$((failures + 1))
    fi
  done
done

expect_refusal() {
  local name=$1 pattern=$2
  shift 2
  out=$("$@" 2>&1)
  rc=$?
  if [ "$rc" -eq 2 ] && grep -q -- "$pattern" <<<"$out"; then echo "ok   $name"; else echo "FAIL $name: exit $rc: $out"; failures=$((failures + 1)); fi
}
expect_refusal sizes-differ "image sizes differ" "$memory" ssim "$work/a.png" "$work/c.png"
expect_refusal too-small "smaller than the 11x11 window" "$memory" ssim "$work/odd.png" "$work/odd.png" --mode gaussian
expect_refusal too-small-skimage "smaller than the 7x7 window" "$memory" ssim "$work/odd.png" "$work/odd.png" --mode skimage
expect_refusal missing-file "cannot read image" "$memory" ssim "$work/none.png" "$work/a.png"
expect_refusal bad-mode "neither 'gaussian' nor 'skimage'" "$memory" ssim "$work/a.png" "$work/a.png" --mode fancy

echo "$failures failure(s)"
[ "$failures" -eq 0 ]
