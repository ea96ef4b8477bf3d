#!/usr/bin/env bash
# The public headers are the manual, and a program that includes them must not need any
# third-party library's headers: only the C++ standard library, the C library under it,
# and Vulkan in the GPU interop header. For each installed header this compiles a file that
# includes only it (so it is also self-contained), records every file the preprocessor opened, and
# fails on any file that is neither labbra's, nor the compiler's, nor owned by the C library or the
# kernel headers packages.
#
# usage: public_headers_test.sh CXX INCLUDE_DIR [INCLUDE_DIR...]
set -euo pipefail
cxx="$1"
shift
include_args=()
for dir in "$@"; do include_args+=("-I$dir"); done
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Headers whose inclusion of Vulkan is the point of them.
vulkan_allowed="gpu/vulkan_interop.h"

headers=()
for dir in "$@"; do
  while IFS= read -r h; do headers+=("$h"); done < <(find "$dir/labbra" -name '*.h' | sort)
done
[ "${#headers[@]}" -ge 20 ] || { echo "FAIL: found only ${#headers[@]} public headers in $*"; exit 1; }

roots=()
for dir in "$@"; do roots+=("$(realpath -m "$dir")"); done
failures=0
declare -A system_files=()
# Compile every header at once (one compiler per core), then read the results in order.
# A header's name is its path below labbra/ (face/face.h); its work folder flattens the slash.
header_name() { echo "${1#*/labbra/}"; }
for header in "${headers[@]}"; do
  name="$(header_name "$header")"
  mkdir -p "$work/${name//\//_}"
  echo "#include <labbra/$name>" > "$work/${name//\//_}/main.cpp"
done
printf '%s\n' "${headers[@]}" | xargs -P "$(nproc)" -I{} sh -c \
  'n="$(echo "${1#*/labbra/}" | tr / _)"; shift; "$@" -MD -MF "$0/$n/deps" "$0/$n/main.cpp" 2> "$0/$n/errors"; echo $? > "$0/$n/status"' \
  "$work" {} "$cxx" -std=c++20 -fsyntax-only -Wall -Wextra -Werror "${include_args[@]}"
for header in "${headers[@]}"; do
  name="$(header_name "$header")"
  dir_of_name="$work/${name//\//_}"
  if [ "$(cat "$dir_of_name/status")" != 0 ]; then
    echo "FAIL: <labbra/$name> does not compile on its own:"
    head -n 20 "$dir_of_name/errors"
    failures=$((failures + 1))
    continue
  fi
  # The dependency file lists every opened file after the target; resolve them all in one call.
  while read -r real; do
    case "$real" in
      "$work"/*|"") continue ;;
    esac
    ours=0
    for dir in "${roots[@]}"; do
      case "$real" in "$dir"/labbra/*) ours=1 ;; esac
    done
    [ "$ours" = 1 ] && continue
    case "$real" in
      */include/c++/*|*/lib/gcc/*|*-linux-gnu/c++/*) continue ;;   # the compiler's own headers and libstdc++
      /usr/include/vulkan/*|/usr/include/vk_video/*)
        if [ "$name" != "$vulkan_allowed" ]; then
          echo "FAIL: <labbra/$name> pulls in Vulkan ($real); only <labbra/$vulkan_allowed> may"
          failures=$((failures + 1))
        fi
        continue ;;
    esac
    system_files["$real"]="$name"
  done < <(sed -e 's/\\$//' -e 's/^[^:]*://' "$dir_of_name/deps" | tr ' ' '\n' | sed '/^$/d' | xargs realpath -m)
done

# Everything else must belong to the C library or the kernel's user-space headers (libc6-dev,
# linux-libc-dev): a glm/, nlohmann/, tiny_gltf.h, stb/, ceres/ or eigen3/ path fails here.
if [ "${#system_files[@]}" -gt 0 ]; then
  declare -A owned=()
  while IFS= read -r line; do
    package="${line%%: *}"
    path="${line#*: }"
    owned["$path"]=1
    case "$package" in
      libc6-dev|linux-libc-dev|libc6-dev:*|linux-libc-dev:*) ;;
      *)
        echo "FAIL: <labbra/${system_files[$path]:-?}> includes $path, from the package $package"
        failures=$((failures + 1)) ;;
    esac
  done < <(dpkg-query -S "${!system_files[@]}" 2>/dev/null || true)
  # A path no package owns (a header installed by hand) is third-party too.
  for path in "${!system_files[@]}"; do
    if [ -z "${owned[$path]:-}" ]; then
      echo "FAIL: <labbra/${system_files[$path]}> includes $path, which no Debian package owns"
      failures=$((failures + 1))
    fi
  done
fi

if [ "$failures" -gt 0 ]; then
  echo "public headers: $failures problem(s)"
  exit 1
fi
echo "public headers: ${#headers[@]} headers, each self-contained; beyond labbra they open only the" \
     "C++ and C libraries (${#system_files[@]} C library files) and Vulkan in <labbra/$vulkan_allowed>"
