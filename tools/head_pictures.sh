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
  [smile]=""  # below: the FAPs that come closest to the kit's scanned smile
)
# The smile: the bounded FAP values whose deformation comes closest to the kit's own scanned
# smile, mouthSmile_L + mouthSmile_R (`labbra evaluate expressions`, docs/expressions.md), read
# from its report. (A smile built by hand from FACS action units curled the upper lip out and
# drew the lower one into a ribbon in profile.)
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$labbra" evaluate expressions --shapes mouthSmile_L+mouthSmile_R --report "$work/smile.json" >/dev/null
poses[smile]="$(sed -n '/"faps": {/,/}/p' "$work/smile.json" |
  sed -n 's/^ *"\([a-z0-9_]*\)": \(-\{0,1\}[0-9.e+-]*\),\{0,1\}$/--fap \1=\2/p' | tr '\n' ' ')"
[ -n "${poses[smile]}" ] || { echo "head_pictures.sh: no FAPs in the smile's fit ($work/smile.json)" >&2; exit 1; }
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
