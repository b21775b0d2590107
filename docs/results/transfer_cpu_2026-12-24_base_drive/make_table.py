"""Which of the legged robots' differences breaks the shipped base CoLF? Its SR<0.75 etc. on the base robot model
with one legged-like change at a time, without and with the trot's command shaping (ablation/*.jsonl, written by
ablation/base_ablation.py: one goal, free contact, 100 trials from each of seeds 100, 101, 102), means over the
three seeds. Then the single evaluations in evals/ (colf-mb eval --json). Run from this folder: python3 make_table.py."""
import json
import statistics as st
from collections import defaultdict
from pathlib import Path

here = Path(__file__).parent
rows = defaultdict(list)
for path in sorted((here / "ablation").glob("ablation_s*.jsonl")):
    for line in path.read_text().splitlines():
        r = json.loads(line)
        rows[(r["case"], r["command_shaping"])].append(r)
print("| base drive | command shaping | SR<0.75 (per seed) | SR<0.65 | OGD [m] | falls | robot collisions |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for (case, shaping), rs in rows.items():
    mean = {k: st.mean(r[k] for r in rs) for k in ("sr_075", "sr_065", "ogd_mean", "fallen", "robots_collided")}
    per = " / ".join(f"{r['sr_075']:.2f}" for r in sorted(rs, key=lambda r: r["seed"]))
    print(f"| {case} {rs[0]['params'] or ''} | {shaping} | {mean['sr_075']:.2f} ({per}) | {mean['sr_065']:.2f} | "
          f"{mean['ogd_mean']:.2f} | {mean['fallen']:.2f} | {mean['robots_collided']:.2f} |")
print()
print("| evaluation | SR<0.75 | SR<0.65 | OGD [m] | falls | robot collisions |")
print("| --- | --- | --- | --- | --- | --- |")
for path in sorted((here / "evals").glob("*.json")):
    r = json.loads(path.read_text())
    print(f"| {path.stem} | {r['sr_075']:.2f} | {r['sr_065']:.2f} | {r['ogd_mean']:.2f} | {r['fallen']:.2f} | {r['robots_collided']:.2f} |")
