#!/usr/bin/env bash
# The default head's cost end to end, before and after a change, side by side in one run:
# `labbra render --demo 10` at 512x512 with the default anti-aliasing, and the README demo
# (`labbra say ... --view both`). Each binary runs each case REPS times, interleaved; the medians
# and their ratio go to a Markdown file.
#   bash benchmarks/head_speed.sh OLD_LABBRA NEW_LABBRA OUT.md [REPS]
set -euo pipefail
old="$1" new="$2" out="$3" reps="${4:-3}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
sentence="La pappa col pomodoro è buona, ma la frutta fresca è più buona."
declare -A secs rss
run() {  # binary label case
  local t0 t1 kb
  t0=$(date +%s.%N)
  case "$3" in
    render) /usr/bin/time -f %M -o "$work/rss" "$1" render --demo 10 --size 512x512 -o "$work/r.mp4" >/dev/null ;;
    demo) /usr/bin/time -f %M -o "$work/rss" "$1" say "$sentence" --view both -o "$work/d.mp4" >/dev/null ;;
  esac
  t1=$(date +%s.%N)
  kb=$(tail -n1 "$work/rss")
  secs["$2/$3"]+="$(echo "$t1 - $t0" | bc) "
  rss["$2/$3"]+="$kb "
}
for ((i = 0; i < reps; i++)); do
  for c in render demo; do run "$old" before "$c"; run "$new" after "$c"; done
done
median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
audio=$(ffprobe -v error -show_entries format=duration -of csv=p=0 "$work/d.mp4")
{
  echo "# The default head end to end: before and after ($(date -u +%Y-%m-%d))"
  echo
  echo "Machine: $(nproc) vCPU $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), Vulkan on lavapipe."
  echo "Medians of $reps interleaved runs per binary; real-time factor = media duration / wall time."
  echo "before: \`$old\`; after: \`$new\`."
  echo
  echo "| case | media (s) | before: wall s (x real time), peak RSS MiB | after: wall s (x real time), peak RSS MiB | after / before time |"
  echo "|---|---|---|---|---|"
  for c in render demo; do
    if [ "$c" = render ]; then media=10; what="render --demo 10, 512x512, default AA"; else media="$audio"; what="README demo (say ... --view both, 1024x512)"; fi
    b=$(echo "${secs[before/$c]}" | median); a=$(echo "${secs[after/$c]}" | median)
    rb=$(echo "${rss[before/$c]}" | median); ra=$(echo "${rss[after/$c]}" | median)
    printf '| %s | %.1f | %.2f (%.2fx), %d | %.2f (%.2fx), %d | %.2f |\n' "$what" "$media" "$b" "$(echo "$media / $b" | bc -l)" \
      $((rb / 1024)) "$a" "$(echo "$media / $a" | bc -l)" $((ra / 1024)) "$(echo "$a / $b" | bc -l)"
  done
} > "$out"
cat "$out"
