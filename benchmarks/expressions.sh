#!/usr/bin/env bash
# How well do FAPs reproduce real expressions? `labbra evaluate expressions` (the 24 scored scans)
# on the default head and on the kit's speakers --identity 1..N, to one Markdown file: the table
# per speaker, and the spread of each shape's lip RMS over the speakers.
#   bash benchmarks/expressions.sh OUT.md [N=3] [LABBRA=build/labbra] [FIGURES_DIR]
# FIGURES_DIR (optional): the default head's figures are kept there.
set -euo pipefail
out="$1" n="${2:-3}" labbra="${3:-build/labbra}" figures="${4:-}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
speakers=(default)
for ((i = 1; i <= n; i++)); do speakers+=("$i"); done
for s in "${speakers[@]}"; do
  args=(--report "$work/$s.json")
  [ "$s" = default ] || args+=(--identity "$s")
  [ "$s" = default ] && [ -n "$figures" ] && args+=(-o "$figures")
  start=$(date +%s%N)
  "$labbra" evaluate expressions "${args[@]}" >/dev/null
  echo "$(( ($(date +%s%N) - start) / 1000000 ))" > "$work/$s.wall"
done
python3 - "$work" "$out" "${speakers[@]}" <<'EOF'
import json, statistics, subprocess, sys
work, out, speakers = sys.argv[1], sys.argv[2], sys.argv[3:]
reports = {s: json.load(open(f"{work}/{s}.json")) for s in speakers}
walls = {s: float(open(f"{work}/{s}.wall").read()) / 1000 for s in speakers}
first = reports[speakers[0]]
head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
cpu = open("/proc/cpuinfo").read().split("model name")[1].split("\n")[0].strip(": \t")
name = lambda s: "default head" if s == "default" else f"identity {s}"
lines = [f"# FAPs against the scanned expressions ({len(speakers) - 1} of the kit's identities and the default head)", "",
         f"`labbra evaluate expressions`: for each scan, the bounded FAP values whose deformation on the "
         f"engine's rig comes closest to it (weights: lip region 1, rest of the face "
         f"{first['fit']['weights']['rest_of_face']}). Lip region {first['lip_region_vertices']} vertices, "
         f"face region {first['face_region_vertices']}. {cpu}; at {head}. "
         f"Wall time per speaker: " + ", ".join(f"{name(s)} {walls[s]:.0f} s" for s in speakers) + ".", "",
         "## The default head", "",
         "mm; * held out (zones and weights may be tuned only on the _L shapes, jawOpen and mouthFunnel). "
         "Target: lip RMS <= 1 mm where a target is set.", "",
         "| shape | lip RMS | lip max | face RMS | face max | the scan's own lip RMS / face RMS | target |",
         "|---|---|---|---|---|---|---|"]
for shape, r in first["shapes"].items():
    target = "-" if "target_met" not in r else ("met" if r["target_met"] else "not met")
    lines.append(f"| {shape}{' *' if r['held_out'] else ''} | {r['lip_rms_mm']:.2f} | {r['lip_max_mm']:.2f} | "
                 f"{r['face_rms_mm']:.2f} | {r['face_max_mm']:.2f} | {r['scan_lip_rms_mm']:.2f} / "
                 f"{r['scan_face_rms_mm']:.2f} | {target} |")
if len(speakers) > 1:
    lines += ["", "## Per speaker: lip RMS / face RMS (mm)", "",
              "| shape | " + " | ".join(name(s) for s in speakers) + " | spread (max - min) |",
              "|---|" + "---|" * len(speakers) + "---|"]
    for shape in first["shapes"]:
        v = [reports[s]["shapes"][shape]["lip_rms_mm"] for s in speakers]
        f = [reports[s]["shapes"][shape]["face_rms_mm"] for s in speakers]
        lines.append(f"| {shape} | " + " | ".join(f"{x:.2f} / {y:.2f}" for x, y in zip(v, f)) +
                     f" | {max(v) - min(v):.2f} / {max(f) - min(f):.2f} |")
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
