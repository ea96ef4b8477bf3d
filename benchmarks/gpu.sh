#!/usr/bin/env bash
# labbra_bench on a machine with a Vulkan GPU and little else (no apt, no compiler, no perf, no
# ffmpeg, no Festival, perhaps no lavapipe): the benchmark travels as one folder with the shared
# libraries it needs, and this script (part of the working tree) runs it there.
#
#   bash benchmarks/gpu.sh pack [DIR]             here, after building: build/benchmarks/labbra_bench
#                                                 and its libraries into DIR (default build/gpu-bench,
#                                                 git-ignored; at most 64 MiB)
#   bash benchmarks/gpu.sh run [DIR] [-- OPTIONS]  there: the deformation kernels up to ~16M vertices,
#                                                 the CPU and Vulkan triads, render throughput; the
#                                                 results (Markdown, JSON, the log) go to $OUT if set,
#                                                 else benchmarks/results/
#
# `run` reports mismatches against the CPU reference and carries on; it exits with the
# benchmark's status (0 unless it could not run, 124 when cut off by its time limit: the results
# written so far are kept). OPTIONS go to labbra_bench after the script's own (see
# `labbra_bench --help`; a later option wins). Environment:
#   LABBRA_BENCH             the binary `pack` takes (default build/benchmarks/labbra_bench)
#   LABBRA_GPU_DEVICE        prefer the Vulkan device whose name contains this (default NVIDIA;
#                            another name falls back to the first device)
#   LABBRA_GPU_MAX_VERTICES  the largest mesh (default 16000000: each subdivision of the default head
#                            up to 16M vertices)
#   LABBRA_GPU_BUDGET_S      labbra_bench measures no mesh size projected past this (default 210)
#   LABBRA_GPU_TIMEOUT_S     hard limit on the benchmark process (default 280)
#   LABBRA_GPU_LIBS          force a library set: host, loader, cxx, all or carried (see pick_libraries)
# benchmarks/README.md has the whole procedure.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
max_pack_bytes=$((64 * 1024 * 1024))

die() {
  echo "gpu.sh: $*" >&2
  exit 1
}

# glibc's own libraries: the dynamic loader and the libraries that must come from the same glibc
# build as it. They are used only when the host's glibc is too old for the binary (see
# pick_libraries); libdl, libpthread and librt are carried for the host's driver libraries, which
# still name them.
is_glibc() {
  case "$1" in
    ld-linux*.so* | libc.so.* | libm.so.* | libmvec.so.* | libpthread.so.* | libdl.so.* | librt.so.* | \
      libresolv.so.* | libutil.so.* | libanl.so.*) return 0 ;;
  esac
  return 1
}

pack() {
  local dir="${1:-$root/build/gpu-bench}"
  local bench="${LABBRA_BENCH:-$root/build/benchmarks/labbra_bench}"
  [[ -x "$bench" ]] || die "no benchmark at $bench: build it first (cmake --build build --target labbra_bench)"
  command -v ldd >/dev/null || die "pack needs ldd"
  if ldd "$bench" | grep -q "not found"; then
    ldd "$bench" | grep "not found" >&2
    die "$bench needs libraries this machine lacks"
  fi
  rm -rf "$dir"
  mkdir -p "$dir/bin" "$dir/lib" "$dir/cxx" "$dir/loader" "$dir/glibc"
  cp "$bench" "$dir/bin/labbra_bench"
  # Debug information is most of the binary, and nothing on the GPU machine would read it.
  command -v strip >/dev/null && strip --strip-debug "$dir/bin/labbra_bench"
  local name path libc_dir=""
  # "NAME => PATH (ADDRESS)", or "PATH (ADDRESS)" for the dynamic loader.
  while read -r name path; do
    [[ -f "$path" ]] || continue
    case "$name" in
      libstdc++.so.* | libgcc_s.so.*) cp -L "$path" "$dir/cxx/$name" ;;
      libvulkan.so.*) cp -L "$path" "$dir/loader/$name" ;;
      *)
        if is_glibc "$name"; then
          cp -L "$path" "$dir/glibc/$name"
          [[ "$name" == libc.so.* ]] && libc_dir="$(dirname "$path")"
        else
          cp -L "$path" "$dir/lib/$name"
        fi
        ;;
    esac
  done < <(ldd "$bench" | awk '$2 == "=>" && $3 ~ /^\// { print $1, $3; next }
                               $1 ~ /^\// { n = split($1, p, "/"); print p[n], $1 }')
  [[ -n "$libc_dir" ]] || die "ldd named no libc for $bench"
  local extra
  for extra in libdl.so.2 libpthread.so.0 librt.so.1 libm.so.6; do
    [[ -f "$libc_dir/$extra" && ! -f "$dir/glibc/$extra" ]] && cp -L "$libc_dir/$extra" "$dir/glibc/$extra"
  done
  ls "$dir"/glibc/ld-linux*.so* >/dev/null 2>&1 || die "ldd named no dynamic loader for $bench"
  local bytes
  bytes="$(du -sb "$dir" | cut -f1)"
  {
    echo "labbra_bench packed $(date -u +%Y-%m-%dT%H:%M:%SZ) by benchmarks/gpu.sh"
    echo "commit: $(git -C "$root" describe --always --dirty 2>/dev/null || echo unknown)"
    echo "built on: $(uname -srm), $(ldd --version 2>&1 | head -n 1)"
    echo "bytes: $bytes"
    echo
    echo "ldd of the benchmark:"
    ldd "$bench"
    echo
    echo "sha256:"
    (cd "$dir" && find . -type f ! -name MANIFEST | sort | xargs sha256sum)
  } >"$dir/MANIFEST"
  if ((bytes > max_pack_bytes)); then
    die "the pack is $bytes bytes, more than the $max_pack_bytes a carried folder may hold"
  fi
  if git -C "$root" rev-parse --git-dir >/dev/null 2>&1; then
    git -C "$root" check-ignore -q "$dir" || echo "gpu.sh: warning: $dir is not git-ignored; a carried path must be" >&2
  fi
  echo "packed $dir: $((bytes / 1024)) KiB"
  (cd "$dir" && find . -type f | sort | sed 's/^/  /')
}

# Which libraries the benchmark runs with, from the host's first: the fewer carried ones, the
# fewer mismatches with the host's Vulkan loader and driver. Each set is tried with --help and
# LD_BIND_NOW (which loads every library and resolves every symbol and its version, so that an old
# host loader without a function the benchmark calls fails here, not halfway; no device is
# touched):
#   host     the host's libstdc++, libgcc_s and Vulkan loader; only labbra's own dependencies carried
#   loader   ... and the carried Vulkan loader (the host has none)
#   cxx      ... the carried libstdc++ and libgcc_s (the host's are older than the build's)
#   all      both
#   carried  the carried glibc and dynamic loader as well (the host's glibc is older than the
#            build's); the host's driver then runs on the carried glibc, which is newer
# Sets `libs` (the name) and `cmd` (the command line before the benchmark's options).
pick_libraries() {
  local dir="$1" set ld
  local loaders=("$dir"/glibc/ld-linux*.so*)
  ld="${loaders[0]}"
  local sets=(host loader cxx all carried)
  [[ -n "${LABBRA_GPU_LIBS:-}" ]] && sets=("$LABBRA_GPU_LIBS")
  for set in "${sets[@]}"; do
    local path="$dir/lib"
    case "$set" in
      host) ;;
      loader) path="$path:$dir/loader" ;;
      cxx) path="$path:$dir/cxx" ;;
      all) path="$path:$dir/cxx:$dir/loader" ;;
      carried) path="$path:$dir/cxx:$dir/loader:$dir/glibc" ;;
      *) die "LABBRA_GPU_LIBS must be host, loader, cxx, all or carried" ;;
    esac
    if [[ "$set" == carried ]]; then
      cmd=("$ld" --library-path "$path" "$dir/bin/labbra_bench")
      if LD_BIND_NOW=1 "${cmd[@]}" --help >/dev/null 2>"$tmp/probe.txt"; then
        libs="$set"
        return 0
      fi
    else
      cmd=(env "LD_LIBRARY_PATH=$path${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$dir/bin/labbra_bench")
      if LD_BIND_NOW=1 "${cmd[@]}" --help >/dev/null 2>"$tmp/probe.txt"; then
        libs="$set"
        return 0
      fi
    fi
    echo "gpu.sh: libraries '$set' do not load: $(head -c 300 "$tmp/probe.txt")" >&2
  done
  die "the benchmark does not start with any library set"
}

# The Vulkan drivers the loader will find; when none is NVIDIA's but its library is on the
# machine (a container given the driver's libraries but not its ICD manifest), a manifest of our
# own points the loader at it.
pick_driver() {
  if [[ -n "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]]; then
    echo "Vulkan drivers: as set, ${VK_DRIVER_FILES:-$VK_ICD_FILENAMES}"
    return 0
  fi
  local manifests=() d
  for d in /etc/vulkan/icd.d /usr/share/vulkan/icd.d /usr/local/share/vulkan/icd.d \
    "${XDG_DATA_HOME:-$HOME/.local/share}/vulkan/icd.d"; do
    [[ -d "$d" ]] && for f in "$d"/*.json; do [[ -f "$f" ]] && manifests+=("$f"); done
  done
  echo "Vulkan driver manifests: ${manifests[*]:-none}"
  local m
  for m in "${manifests[@]}"; do
    grep -qi nvidia "$m" && return 0
  done
  local lib=""
  for d in /usr/lib/x86_64-linux-gnu /usr/lib64 /usr/lib /lib/x86_64-linux-gnu /usr/local/nvidia/lib64; do
    [[ -e "$d/libGLX_nvidia.so.0" ]] && lib="$d/libGLX_nvidia.so.0" && break
  done
  if [[ -n "$lib" ]]; then
    printf '{"file_format_version": "1.0.0", "ICD": {"library_path": "%s", "api_version": "1.3.0"}}\n' "$lib" \
      >"$tmp/nvidia_icd.json"
    export VK_DRIVER_FILES="$tmp/nvidia_icd.json" VK_ICD_FILENAMES="$tmp/nvidia_icd.json"
    echo "Vulkan drivers: no NVIDIA manifest, but $lib: using a manifest of our own"
  fi
}

run() {
  local dir=build/gpu-bench
  if [[ $# -gt 0 && "$1" != "--" ]]; then
    dir="$1"
    shift
  fi
  [[ "${1:-}" == "--" ]] && shift
  [[ -d "$dir" ]] || dir="$root/$dir"
  [[ -x "$dir/bin/labbra_bench" ]] || die "no packed benchmark in $dir (bash benchmarks/gpu.sh pack DIR, then carry DIR)"
  dir="$(cd "$dir" && pwd)"
  local outdir="${OUT:-$root/benchmarks/results}"
  mkdir -p "$outdir"
  tmp="$(mktemp -d)"
  trap 'rm -rf "$tmp"' EXIT
  local started=$SECONDS
  echo "== labbra GPU benchmark, $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "host: $(uname -srm), $(nproc 2>/dev/null || echo '?') CPUs, $(awk '/MemTotal/ { printf "%.0f GiB", $2 / 1048576 }' /proc/meminfo 2>/dev/null)"
  if command -v nvidia-smi >/dev/null; then
    nvidia-smi --query-gpu=name,driver_version,memory.total,pcie.link.gen.current,pcie.link.width.current \
      --format=csv,noheader 2>&1 | sed 's/^/nvidia-smi: /' || true
  fi
  sed -n '1,2p' "$dir/MANIFEST" 2>/dev/null | sed 's/^/pack: /'
  pick_driver
  pick_libraries "$dir"
  echo "libraries: $libs"
  local json="$tmp/results.json" md="$tmp/results.md" log="$tmp/results.log"
  local args=(--json "$json" --out "$md" --no-end-to-end --runs 10 --case-seconds 2
    --max-vertices "${LABBRA_GPU_MAX_VERTICES:-16000000}" --time-budget "${LABBRA_GPU_BUDGET_S:-210}"
    --device "${LABBRA_GPU_DEVICE:-NVIDIA}" "$@")
  local limit=()
  command -v timeout >/dev/null && limit=(timeout -k 10 "${LABBRA_GPU_TIMEOUT_S:-280}")
  echo "running: ${cmd[*]} ${args[*]}"
  local rc=0
  # Progress goes to the log and the terminal; the Markdown, which labbra_bench also prints, is
  # in its file.
  set +e
  "${limit[@]}" "${cmd[@]}" "${args[@]}" 2>&1 >/dev/null | tee "$log"
  rc="${PIPESTATUS[0]}"
  set -e
  ((rc == 124)) && echo "gpu.sh: cut off after ${LABBRA_GPU_TIMEOUT_S:-280} s; the results hold what was measured"
  # Results named after the date and the device.
  local device slug base
  device="$(sed -n 's/^  "device": "\([^"]*\)".*/\1/p' "$json" 2>/dev/null | head -n 1 || true)"
  local name="${device#Vulkan: }"
  name="${name%%;*}"
  name="${name%%,*}"
  name="${name%% (*}"
  slug="$(printf '%s' "$name" | tr '[:upper:]' '[:lower:]' | tr -c '[:lower:][:digit:]' '-' | sed 's/--*/-/g; s/^-//; s/-$//' | cut -c1-40)"
  base="$outdir/$(date -u +%Y-%m-%d)-gpu-${slug:-unknown}"
  if [[ -f "$md" ]]; then
    {
      echo "<!-- benchmarks/gpu.sh run: $(date -u +%Y-%m-%dT%H:%M:%SZ), libraries: $libs, exit $rc."
      echo "     Reproduce: bash benchmarks/gpu.sh pack build/gpu-bench here, then carry build/gpu-bench"
      echo "     and run bash benchmarks/gpu.sh run build/gpu-bench on the GPU machine (benchmarks/README.md). -->"
      echo
      cat "$md"
    } >"$base.md"
  fi
  local written=("$base.log")
  cp "$log" "$base.log"
  [[ -f "$base.md" ]] && written=("$base.md" "${written[@]}")
  if [[ -f "$json" ]]; then
    cp "$json" "$base.json"
    written=("$base.json" "${written[@]}")
  fi
  echo "== device: ${device:-unknown}"
  if command -v nvidia-smi >/dev/null && [[ "$device" == *llvmpipe* || "$device" == "Vulkan: none"* ]]; then
    echo "gpu.sh: WARNING: this machine has an NVIDIA GPU but the benchmark ran on '${name:-no device}'" \
      "(driver manifests above; LABBRA_GPU_DEVICE)"
  fi
  [[ -f "$json" ]] && cat "$json"
  echo "== results: ${written[*]} ($((SECONDS - started)) s, exit $rc)"
  return "$rc"
}

case "${1:-}" in
  pack)
    shift
    pack "$@"
    ;;
  run)
    shift
    run "$@"
    ;;
  *)
    awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"
    exit 2
    ;;
esac
