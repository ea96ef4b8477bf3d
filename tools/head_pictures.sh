#!/usr/bin/env bash
# The default head's pictures: neutral, /a/, /p/, /f/, /u/ and a smile, each in front,
# three-quarter and profile view at 1024x1024 with the key light's soft shadows (18 PNGs, not
# committed), one strip per pose
# (the three views side by side at 512x512, JPEG) and one of six speakers, for the README and
# docs/default_head.md.
#   bash tools/head_pictures.sh [OUTPUT_DIR]   (default docs/images/head; needs build/labbra, ffmpeg)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/images/head}"
labbra="${LABBRA:-build/labbra}"
mkdir -p "$out"
declare -A poses=(
  [neutral]=""
  [a]="--phone a1"
  [p]="--phone p"
  [f]="--phone f"
  [u]="--phone u1"
  [smile]="--expression joy"
)
# The smile: FAP 2's joy (engine/data/default_head/high_level.json), which the scanned head shows
# through its own shapes (mouthSmile, cheekSquint, eyeSquint, a little mouthUpperUp). The FAPs'
# closest match to the scanned smile (docs/expressions.md) had hard creases at the corners.
for pose in neutral a p f u smile; do
  for view in front three-quarter profile; do
    # shellcheck disable=SC2086
    "$labbra" pose ${poses[$pose]} --shadows 0.85 --view "$view" --size 1024x1024 -o "$out/${pose}_${view}.png" >/dev/null
  done
  ffmpeg -nostdin -loglevel error -y -i "$out/${pose}_front.png" -i "$out/${pose}_three-quarter.png" \
    -i "$out/${pose}_profile.png" -filter_complex "[0]scale=512:512[a];[1]scale=512:512[b];[2]scale=512:512[c];[a][b][c]hstack=3" \
    -q:v 3 "$out/${pose}_all.jpg"
  echo "$out/${pose}_{front,three-quarter,profile}.png $out/${pose}_all.jpg"
done
# Six of the kit's speakers (--identity 1..6), three-quarter view, in one strip.
speakers=()
for seed in 1 2 3 4 5 6; do
  "$labbra" pose --identity "$seed" --shadows 0.85 --view three-quarter --size 512x512 -o "$out/speaker_$seed.png" >/dev/null
  speakers+=(-i "$out/speaker_$seed.png")
done
ffmpeg -nostdin -loglevel error -y "${speakers[@]}" -filter_complex "hstack=6,scale=1536:256" -q:v 3 "$out/speakers.jpg"
echo "$out/speaker_{1..6}.png $out/speakers.jpg"
