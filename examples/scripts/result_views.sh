#!/usr/bin/env bash
# Render an optimization's result beside its reference from three angles, with isopath
# itself: the result grid (result.vol) as a cubic sdfgrid on the left, the reference
# (target.obj, in the same frame) on the right.
#   examples/scripts/result_views.sh OUT_DIR [SPP]
# writes OUT_DIR/views_{0,120,240}.png (256x128). Needs the release build of `render`
# (cargo build --release -p isopath-examples --bin render).
set -euo pipefail
out=${1:?usage: result_views.sh OUT_DIR [SPP]}
spp=${2:-64}
here=$(cd "$(dirname "$0")/.." && pwd)
render="$here/../target/release/render"
[ -x "$render" ] || { echo "result_views.sh: build it first: cargo build --release -p isopath-examples --bin render" >&2; exit 1; }
for f in result.vol target.obj; do
    [ -f "$out/$f" ] || { echo "result_views.sh: $out/$f is missing (run optimize with a reference mesh)" >&2; exit 1; }
done
# The .vol header: "VOL", version, encoding (i32), resolution (3 x i32), channels (i32),
# then the bounding box (6 x f32): the grid's cube.
read -r nx ny nz <<< "$(od -A n -t d4 -j 8 -N 12 "$out/result.vol")"
read -r x0 y0 z0 x1 y1 z1 <<< "$(od -A n -t f4 -j 24 -N 24 "$out/result.vol" | tr "\n" " ")"
# Coefficient i of an N-wide axis sits at lo + (hi - lo)(i + 0.5)/N; the loader puts file
# sample i at i/(N - 1) of the unit cube, so scale by (hi - lo)(N - 1)/N and shift by
# lo + (hi - lo)/(2N).
place() { awk -v lo="$1" -v hi="$2" -v n="$3" -v what="$4" 'BEGIN {
    if (what == "scale") printf "%.9g", (hi - lo) * (n - 1) / n; else printf "%.9g", lo + (hi - lo) / (2 * n) }'; }
scale="$(place "$x0" "$x1" "$nx" scale), $(place "$y0" "$y1" "$ny" scale), $(place "$z0" "$z1" "$nz" scale)"
shift="$(place "$x0" "$x1" "$nx" shift), $(place "$y0" "$y1" "$ny" shift), $(place "$z0" "$z1" "$nz" shift)"
abs_out=$(cd "$out" && pwd)
for angle in 0 120 240; do
    "$render" "$here/scenes/result_beside_target.xml" --spp "$spp" \
        -D "result=$abs_out/result.vol" -D "target=$abs_out/target.obj" \
        -D "grid_scale=$scale" -D "grid_shift=$shift" -D "angle=$angle" \
        -o "$abs_out/views_$angle.png"
done
echo "wrote $abs_out/views_{0,120,240}.png"
