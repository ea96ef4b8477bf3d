#!/usr/bin/env bash
# Where a frame of `labbra render` goes on lavapipe, counted in instructions (callgrind), which
# do not change with the host's load the way seconds do on a shared 2-vCPU machine.
#
#   bash benchmarks/render_profile.sh OUT.md [SIZE] [SUPERSAMPLE]
#
# Two runs of the demo animation, of 2 and 18 frames, each under callgrind with one profile per
# thread; their difference is 16 frames without the start-up (face build, rig, pipeline
# compiles). Per thread: its instructions per frame and the object they run in (JIT: code that
# llvmpipe compiled, the shaders and its rasteriser). The threads are listed in the order they
# were created; with Mesa 22.3 lavapipe that is the main thread, lavapipe's queue thread (the
# command buffer: vertex shading, triangle setup, binning), llvmpipe's rasteriser threads
# (fragment shading, blits), then its compute threads, then the writer. ffmpeg, a process of its
# own, is not counted. Takes about 4 minutes (valgrind runs everything some 50x slower). Needs
# valgrind (.ci/packages.txt). KEEP=1 keeps the profiles (and says where); PROFILES=DIR
# summarises such a directory again without running.
set -euo pipefail
out=${1:?usage: render_profile.sh OUT.md [SIZE] [SUPERSAMPLE]}
size=${2:-512x512}
supersample=${3:-1.5}
labbra=${LABBRA:-build/labbra}
export VK_DRIVER_FILES=${VK_DRIVER_FILES:-/usr/share/vulkan/icd.d/lvp_icd.x86_64.json}
work=$(mktemp -d)
if [ -n "${KEEP:-}" ]; then echo "profiles in $work" >&2; else trap "rm -rf '$work'" EXIT; fi

profile() {  # $1 frames
  local seconds
  seconds=$(awk -v f="$1" 'BEGIN { printf "%.2f", f * 0.04 }')
  valgrind --tool=callgrind --separate-threads=yes --callgrind-out-file="$work/cg$1" \
    "$labbra" render --demo "$seconds" --size "$size" --supersample "$supersample" -o "$work/v$1.mp4" \
    > "$work/log$1" 2>&1 || { cat "$work/log$1" >&2; exit 1; }
}
if [ -n "${PROFILES:-}" ]; then
  work=$PROFILES  # the profiles of an earlier run (KEEP=1 prints where), summarised again
else
  profile 2 &
  profile 18 &
  wait
fi

# Per thread file: the total, and the share of JIT code, libvulkan_lvp, the labbra binary, libc.
summarise() {  # $1 callgrind file -> "total jit lvp labbra other"
  callgrind_annotate --auto=no --threshold=100 "$1" 2>/dev/null |
    sed -E 's/,//g' |
    awk '
      /PROGRAM TOTALS/ { total = $1; next }
      /^ *[0-9]+ \(/ {
        n = $1
        if ($0 ~ /\[\?\?\?\]/) jit += n
        else if ($0 ~ /libvulkan_lvp/) lvp += n
        else if ($0 ~ /\/labbra\]/) own += n
        else other += n
      }
      END { printf "%.0f %.0f %.0f %.0f %.0f\n", total, jit, lvp, own, other }'
}

perFrame() {  # $1 label, then 5 counts over 16 frames -> a table row in millions a frame
  awk -v label="$1" -v a="$2" -v b="$3" -v c="$4" -v d="$5" -v e="$6" \
    'BEGIN { f = 16e6; printf "| %s | %.1f | %.1f | %.1f | %.1f | %.1f |\n", label, a / f, b / f, c / f, d / f, e / f }'
}

{
  echo "# Where a frame of labbra render goes (callgrind instructions)"
  echo
  echo "- Host: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) hardware threads"
  echo "- Vulkan: $(grep -m1 -o 'llvmpipe[^)]*)' "$work/log18" || echo lavapipe)"
  echo "- Command: \`labbra render --demo\` at $size, supersample $supersample; 16 frames = the run of 18 minus the run of 2"
  echo "- Per frame, millions of instructions (Ir). JIT: code llvmpipe compiled (shaders, rasteriser); lvp: libvulkan_lvp.so; labbra: the engine"
  echo
  echo "| threads | what runs there | total | JIT | lvp | labbra | other |"
  echo "|---|---|---|---|---|---|---|"
  # Threads 3 and 4 share the rasteriser's tiles as they come free, and 5 and 6 the compute
  # groups: only their sums are stable from run to run.
  all=(0 0 0 0 0)
  for group in "1:main: the animation, recording, the readback" "2:lavapipe's queue: vertex shading, setup, binning" \
               "3 4:llvmpipe's rasterisers: fragment shading, blits" "5 6:llvmpipe's compute: the deformation" "7 8:the writer (the pipe to ffmpeg)"; do
    ids=${group%%:*}
    what=${group#*:}
    sum=(0 0 0 0 0)
    for id in $ids; do
      long=$(printf "%s/cg18-%02d" "$work" "$id")
      short=$(printf "%s/cg2-%02d" "$work" "$id")
      [ -e "$long" ] || continue
      read -r t1 j1 l1 o1 x1 < <(summarise "$long")
      if [ -e "$short" ]; then read -r t0 j0 l0 o0 x0 < <(summarise "$short"); else t0=0 j0=0 l0=0 o0=0 x0=0; fi
      row=($((t1 - t0)) $((j1 - j0)) $((l1 - l0)) $((o1 - o0)) $((x1 - x0)))
      for k in 0 1 2 3 4; do sum[k]=$((sum[k] + row[k])); all[k]=$((all[k] + row[k])); done
    done
    perFrame "${ids// /, } | $what" "${sum[@]}"
  done
  perFrame "all |" "${all[@]}"
} > "$out.tmp"
mv "$out.tmp" "$out"
echo "wrote $out"
