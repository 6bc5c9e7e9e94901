#!/bin/sh
# The captured-demo benchmark of docs/benchmark.md, from HOT3D's sample in ../shared/data:
#   docs/captured/make-benchmark.sh OUT     (then: dina eval OUT/manifest.toml --out OUT/eval)
# VARIANTS (a TOML list, default ["dina", "rina", "contact"]) sets the manifest's variants.
# Writes into OUT (a folder outside git: the demos are HOT3D data, under its licence):
# - hot3d_fNN.toml: every frame where a hand touches an object with a mesh (the right hand on
#   the mouse in frames 0-14 of Quest3/P0002_273c2819), imported exactly by `dina import hot3d`;
# - fit_builtin_fNN.toml, fit_cc0_fNN.toml: frames 0, 3, 6, 9 and 12 fitted from the captured
#   keypoints onto the built-in and the CC0 hand by `dina fit` (what a fit loses);
# - manifest.toml: each demo against its own mouse, the mouse scaled by 0.8 and six YCB objects.
set -eu
OUT=${1:?usage: make-benchmark.sh OUT}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
DINA=${DINA:-dina}
DATA=$ROOT/../shared/data
H=$DATA/captured/hot3d
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
MOUSE=$H/object_library/265826671143948.glb
OTHERS="011_banana 010_potted_meat_can 009_gelatin_box 061_foam_brick 025_mug 005_tomato_soup_can"
M=$OUT/manifest.toml
{
  echo "# Captured demos (HOT3D, Quest3/P0002_273c2819) against the mouse, the mouse x0.8 and six YCB objects."
  echo "# Made by docs/captured/make-benchmark.sh; run with: dina eval $M --out $OUT/eval"
  echo 'seeds = [0]'
  echo "variants = ${VARIANTS:-[\"dina\", \"rina\", \"contact\"]}"
} > "$M"
pairs() {
  {
    printf '[[pair]]\ndemo = "%s"\ntarget = "%s"\n' "$1" "$MOUSE"
    printf '[[pair]]\ndemo = "%s"\ntarget = "%s"\nscale = 0.8\n' "$1" "$MOUSE"
    for o in $OTHERS; do
      printf '[[pair]]\ndemo = "%s"\ntarget = "%s"\n' "$1" "$DATA/objects/ycb/$o.obj"
    done
  } >> "$M"
}
for k in $(seq 0 14); do
  f=$(printf %02d "$k")
  "$DINA" import hot3d "$H/Quest3/P0002_273c2819" --objects "$H/object_library" --frame "$k" --hand right \
    --object mouse -o "$OUT/hot3d_f$f.toml" --keypoints "$OUT/keypoints_f$f.json" > /dev/null
  pairs "$OUT/hot3d_f$f.toml"
done
for k in 0 3 6 9 12; do
  f=$(printf %02d "$k")
  "$DINA" fit --hand builtin --keypoints "$OUT/keypoints_f$f.json" -o "$OUT/fit_builtin_f$f.toml" > "$OUT/fit_builtin_f$f.log"
  "$DINA" fit --hand "$DATA/hands/makehuman_right_hand.json" --keypoints "$OUT/keypoints_f$f.json" \
    -o "$OUT/fit_cc0_f$f.toml" > "$OUT/fit_cc0_f$f.log"
  pairs "$OUT/fit_builtin_f$f.toml"
  pairs "$OUT/fit_cc0_f$f.toml"
done
echo "$M: $(grep -c '^\[\[pair\]\]' "$M") pairs"
