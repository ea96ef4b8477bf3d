#!/usr/bin/env bash
# Does legibility depend on the speaker? `labbra evaluate lipreading` (defaults: 21 consonants x
# a i u x 5 repetitions, five conditions, the frozen pixel reader) on the default head and on
# the kit's speakers --identity 1..N, one table row per speaker and condition, to a Markdown file.
#   bash benchmarks/lipreading_speakers.sh OUT.md [N=5] [LABBRA=build/labbra]
# (LIPREADING_ARGS="--consonants p,t --repetitions 2" for a quick try: the table says so.)
set -euo pipefail
out="$1" n="${2:-5}" labbra="${3:-build/labbra}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
speakers=(default)
for ((i = 1; i <= n; i++)); do speakers+=("$i"); done
for s in "${speakers[@]}"; do
  args=()
  [ "$s" = default ] || args=(--identity "$s")
  # shellcheck disable=SC2086
  "$labbra" evaluate lipreading "${args[@]}" ${LIPREADING_ARGS:-} -o "$work/$s" >/dev/null
done
python3 - "$work" "$out" "${speakers[@]}" <<'EOF'
import json, subprocess, sys
work, out, speakers = sys.argv[1], sys.argv[2], sys.argv[3:]
reports = {s: json.load(open(f"{work}/{s}/report.json")) for s in speakers}
first = reports[speakers[0]]
conditions = list(first["conditions"].keys())
head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
cpu = open("/proc/cpuinfo").read().split("model name")[1].split("\n")[0].strip(": \t")
lines = [f"# Lip reading per speaker ({len(speakers) - 1} of the kit's identities and the default head)", "",
         f"`labbra evaluate lipreading` ({len(first['consonants'])} consonants x "
         f"{' '.join(first['vowels'])} x {first['repetitions']} repetitions, seed {first['seed']}), "
         f"`--identity N` for speaker N; the same frozen pixel reader. {first['device']}, "
         f"{cpu}; at {head}.", "",
         "Correct (21-way) / Italian group correct / errors inside a group, per condition:", "",
         "| speaker | " + " | ".join(conditions) + " | /p b m/ and /f v/ vs the rest (front) | wall s |",
         "|---|" + "---|" * len(conditions) + "---|---|"]
for s in speakers:
    r = reports[s]
    cells = []
    for c in conditions:
        k = r["conditions"][c]
        cells.append(f"{100 * k['accuracy']:.1f} / {100 * k['group_accuracy_overall']['accuracy']:.1f} / "
                     f"{100 * k['errors_within_groups']['fraction']:.0f} %")
    front = r["conditions"][conditions[0]]
    pair = f"{100 * front['bilabial_vs_rest']['balanced_accuracy']:.1f}, {100 * front['labiodental_vs_rest']['balanced_accuracy']:.1f} %"
    name = "default head" if s == "default" else f"identity {s}"
    lines.append(f"| {name} | " + " | ".join(cells) + f" | {pair} | {r['wall_s']:.0f} |")
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
