#!/usr/bin/env bash
# The subsystems of engine/ (and the fitter) depend on each other in one direction only. Each may
# include its own files and those of the subsystems below it (docs/architecture.md):
#   util: nothing; mpeg4: util; face: mpeg4; gpu: face; media: gpu; speech: mpeg4;
#   bridge: face, speech; interop: bridge, media; apps: everything; fitting: speech, media.
# "Below" is transitive: face may include util because mpeg4 may. Every source and public header
# must sit in a subsystem folder. Fails listing each include that goes the wrong way.
#
# usage: layers_test.sh SOURCE_DIR
set -euo pipefail
root="$1"
declare -A direct=(
  [util]="" [mpeg4]="util" [face]="mpeg4" [gpu]="face" [media]="gpu" [speech]="mpeg4"
  [bridge]="face speech" [interop]="bridge media" [apps]="interop" [fitting]="speech media"
)
subsystems="util mpeg4 face gpu media speech bridge interop apps fitting"
# apps may use every engine subsystem, not only what interop reaches (e.g. a future one beside it).
declare -A allowed=()
closure() {
  local s="$1" out="$1" d
  for d in ${direct[$s]}; do out="$out $(closure "$d")"; done
  echo "$out"
}
for s in $subsystems; do allowed[$s]=" $(closure "$s" | tr ' ' '\n' | sort -u | tr '\n' ' ') "; done
allowed[apps]=" util mpeg4 face gpu media speech bridge interop apps "

failures=0
checked=0
while IFS= read -r file; do
  rel="${file#"$root"/}"
  case "$rel" in
    engine/src/*/*|engine/include/labbra/*/*|fitting/src/*|fitting/include/labbra/fitting/*) ;;
    *) echo "FAIL: $rel is not in a subsystem folder"; failures=$((failures + 1)); continue ;;
  esac
  case "$rel" in
    engine/src/*) owner="$(echo "$rel" | cut -d/ -f3)" ;;
    engine/include/labbra/*) owner="$(echo "$rel" | cut -d/ -f4)" ;;
    fitting/*) owner=fitting ;;
  esac
  if [ -z "${allowed[$owner]+x}" ]; then
    echo "FAIL: $rel is in '$owner', which is not a subsystem ($subsystems)"
    failures=$((failures + 1))
    continue
  fi
  checked=$((checked + 1))
  # Includes of the form "labbra/SUB/..." (public) or "SUB/..." (private, from engine/src).
  while IFS=: read -r line target; do
    sub="${target#labbra/}"
    sub="${sub%%/*}"
    case " $subsystems " in *" $sub "*) ;; *) continue ;; esac
    case "${allowed[$owner]}" in
      *" $sub "*) ;;
      *) echo "FAIL: $rel:$line ($owner) includes $target ($sub); $owner may include only:${allowed[$owner]}"
         failures=$((failures + 1)) ;;
    esac
  done < <(grep -noE '^\s*#\s*include\s*[<"][^>"]+[>"]' "$file" | sed -E 's/:\s*#\s*include\s*[<"]([^>"]+)[>"]/:\1/')
done < <(find "$root/engine/src" "$root/engine/include" "$root/fitting/src" "$root/fitting/include" \
              -type f \( -name '*.cpp' -o -name '*.h' -o -name '*.inc' \) | sort)

[ "$checked" -ge 50 ] || { echo "FAIL: only $checked files checked"; exit 1; }
if [ "$failures" -gt 0 ]; then
  echo "layers: $failures include(s) against the direction of the layers"
  exit 1
fi
echo "layers: $checked files, every include goes down the layers"
