"""The report table of the 2026-12-23 H100 fine-tunes: each run's checkpoint chosen on the selection set
(evals_s200/, 50 trials, seed 200; the best SR<0.75, then fewer falls), evaluated on the CPU here on three
other trial sets (evals100/, 100 trials each, seeds 100-102, one goal, free contact). Run from this folder."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
picks = {"colf_seed0": 1250, "colf_seed1": 1250, "colf_seed2": 1100, "mappo_aac_seed0": 650}
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided")
print("| run | iteration (env-steps) | selection SR<0.75 (seed 200, 50) | SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
per_run = {}
for run, it in picks.items():
    sel = json.loads((here / "evals_s200" / f"{run}_{it:05d}_s200.json").read_text())["sr_075"]
    rows = [json.loads((here / "evals100" / f"{run}_{it:04d}_s{s}.json").read_text()) for s in (100, 101, 102)]
    mean = {k: st.mean(r[k] for r in rows) for k in keys}
    per_run[run] = mean
    print(f"| {run} | {it} ({it * 6144 / 1e6:.2f} M) | {sel:.2f} | {mean['sr_065']:.2f} | {mean['sr_075']:.2f} | {mean['ogd_mean']:.2f} | "
          f"{mean['fallen']:.2f} | {mean['robots_collided']:.2f} | {' / '.join(format(r['sr_075'], '.2f') for r in rows)} |")
colf = [per_run[f"colf_seed{s}"]["sr_075"] for s in range(3)]
print(f"\nCoLF over its three seeds: SR<0.75 {st.mean(colf):.2f} +- {st.stdev(colf):.2f}")
