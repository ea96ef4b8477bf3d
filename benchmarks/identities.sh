#!/usr/bin/env bash
# The identity tests over the full set of speakers (issue: many speakers, section 1): CI runs the
# same assertions on one to three identities; this runs them on identities 1..N (the articulation
# round trip on 1..M) through LABBRA_TEST_IDENTITIES (tests/test_support.h) and writes one
# Markdown file: per test, passed or failed, its wall time, and what it measured per speaker.
#   bash benchmarks/identities.sh OUT.md [N=50] [M=10] [BUILD=build]
set -uo pipefail
out="$1" n="${2:-50}" m="${3:-10}" build="${4:-build}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
run() {  # name, identities, test binary, gtest filter
  local start rc
  start=$(date +%s)
  LABBRA_TEST_IDENTITIES="$2" "$build/tests/$3" --gtest_filter="$4" >"$work/$1.log" 2>&1
  rc=$?
  echo "$rc $(($(date +%s) - start))" >"$work/$1.status"
}
run rig_gpu_closures "1-$n" identity_test 'Identity.OtherSpeakersGetTheirOwnRigAndSpeakWithClosures'
run every_fap "1-$n" deform_test 'Deform.EveryFapMovesItsFeaturePointByValueTimesFapuOnAnotherSpeaker'
run contact "1-$n" scanned_head_test 'ScannedHeadContact.AndOnOtherSpeakers'
run round_trip "1-$m" lip_model_test 'ArticulationToFaps.RoundTripsOnTheKitsOtherSpeakers'
python3 - "$work" "$out" "$n" "$m" <<'EOF'
import re, subprocess, sys
work, out, n, m = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
cpu = open("/proc/cpuinfo").read().split("model name")[1].split("\n")[0].strip(": \t")
rows = [("rig_gpu_closures", n, "the rig builds; GPU deformation bit-exact (40 random frames, validation on); at 25 fps every /p b m/ brings the inner lips together and every /f v/ the lower lip's inner midpoint (2.3) within 3 mm of the upper teeth's surface"),
        ("every_fap", n, "every FAP 3-68 but the pupils' at +-its test value moves its feature point by value x FAPU within 2 % (a lip's point that the teeth hold falls short only into them)"),
        ("contact", n, "the eye comes at most 0.25 mm through a lid and the lips at most 1.6 mm into the teeth over every Italian target: the worst measured (the default head's bounds, -0.1 and 0.3 mm, are not met on other speakers)"),
        ("round_trip", m, "articulation -> FAPs -> articulation over the Italian table within 0.2 mm")]
lines = [f"# The identity tests over {n} of the kit's speakers", "",
         f"`bash benchmarks/identities.sh` at {head}, {cpu}: the CI tests' own assertions "
         f"(`LABBRA_TEST_IDENTITIES`), on identities 1-{n} (the round trip on 1-{m}).", "",
         "| test | speakers | result | failures | wall s | what it asserts |", "|---|---|---|---|---|---|"]
for name, count, what in rows:
    rc, wall = open(f"{work}/{name}.status").read().split()
    log = open(f"{work}/{name}.log").read()
    failures = len(re.findall(r"Failure\n", log))
    lines.append(f"| {name} | {count} | {'passed' if rc == '0' else 'FAILED'} | {failures} | {wall} | {what} |")
# The contact test prints its measurements per speaker, a block each.
contact = open(f"{work}/contact.log").read()
per = []
for block in re.split(r"\nidentity (?=\d+:\n)", contact)[1:]:
    ident = block.split(":", 1)[0]
    lid = re.search(r"lids: the eye goes (-?[\d.]+) mm", block)
    lip = re.search(r"speech: the lips go (-?[\d.]+) mm into the teeth at worst \((.*)\)$", block, re.M)
    if lid and lip:
        per.append((ident, lid.group(1), lip.group(1), lip.group(2)))
if per:
    lines += ["", "## Contact per speaker (mm; lids: < 0 is behind the lid; lips: > 0 is into the teeth)", "",
              "| identity | lids, deepest | lips into teeth, deepest | where |", "|---|---|---|---|"]
    for ident, lid, lip, where in per:
        lines.append(f"| {ident} | {lid} | {lip} | {where} |")
    lids = [float(p[1]) for p in per]
    lips = [float(p[2]) for p in per]
    lines += ["", f"Lids: worst {max(lids):.2f} mm, {sum(l >= -0.1 for l in lids)} of {len(per)} speakers at or past -0.1 mm "
              f"(the default head's bound). Lips: worst {max(lips):.2f} mm, median {sorted(lips)[len(lips) // 2]:.2f}, "
              f"{sum(l >= 0.3 for l in lips)} of {len(per)} speakers at or past 0.3 mm (the default head's bound)."]
# Which FAPs miss value x FAPU, on how many speakers.
fap_log = open(f"{work}/every_fap.log").read()
misses = {}
for block in fap_log.split("Failure\n")[1:]:
    f = re.search(r"FAP (\d+) (\S+) = (\S+)\n.*?identity (\d+)", block, re.S)
    if f:
        misses.setdefault(f"{f.group(1)} {f.group(2)}", set()).add(int(f.group(4)))
if misses:
    lines += ["", "## FAPs that miss value x FAPU (2 %), and on how many speakers", "",
              "| FAP | speakers |", "|---|---|"]
    for fap, who in sorted(misses.items(), key=lambda kv: -len(kv[1])):
        lines.append(f"| {fap} | {len(who)} |")
# Per test: which assertion failed (file:line), how often, and on how many speakers.
for name, _, _ in rows:
    log = open(f"{work}/{name}.log").read()
    where = {}
    for m in re.finditer(r"(\w+\.cpp:\d+): Failure\n(.*?)identity (\d+)", log, re.S):
        where.setdefault(m.group(1), set()).add(int(m.group(3)))
    if where:
        lines += ["", f"### {name}: failed assertions", "", "| assertion | speakers |", "|---|---|"]
        for w, who in sorted(where.items(), key=lambda kv: -len(kv[1])):
            lines.append(f"| {w} | {len(who)}: {', '.join(str(i) for i in sorted(who))} |")
# The first failures of each test, for the record.
for name, _, _ in rows:
    log = open(f"{work}/{name}.log").read()
    shown = re.findall(r"(\S+:\d+: Failure\n(?:.*\n){1,4})", log)[:3]
    if shown:
        lines += ["", f"### {name}: the first failures", "", "```"] + [s.rstrip() for s in shown] + ["```"]
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
