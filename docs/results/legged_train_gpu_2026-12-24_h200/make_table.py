"""The report table of the 2026-12-24 H200 fine-tunes on legs (CoLF and MAPPO (AAC), seeds 0-2, the observation
statistics refit): each run's checkpoint chosen on the selection set (selection.json: every 100th checkpoint, one goal,
free contact, 50 trials, seed 200; its ranking's first: the best SR<0.75, then fewer falls, then the later iteration), evaluated on three other trial sets
(evals100/, 100 trials each, seeds 100-102). Run from this folder: python3 make_table.py."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
selection = json.loads((here / "selection.json").read_text())["runs"]
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided")
print("| run | pick: iteration (env-steps) | selection SR<0.75 (seed 200, 50) | SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
per_method: dict[str, list[float]] = {}
for run in sorted(selection):
    best = selection[run]["best"][0]  # studies.select_checkpoints.ranking's first
    it = best["iteration"]
    rows = [json.loads((here / "evals100" / f"{run}_it{it}_s{s}.json").read_text()) for s in (100, 101, 102)]
    mean = {k: st.mean(r[k] for r in rows) for k in keys}
    per_method.setdefault(run.rsplit("_seed", 1)[0], []).append(mean["sr_075"])
    print(f"| {run} | {it} ({it * 6144 / 1e6:.2f} M) | {best['sr_075']:.2f} | {mean['sr_065']:.2f} | {mean['sr_075']:.2f} | "
          f"{mean['ogd_mean']:.2f} | {mean['fallen']:.2f} | {mean['robots_collided']:.2f} | "
          f"{' / '.join(format(r['sr_075'], '.2f') for r in rows)} |")
print()
for method, srs in per_method.items():
    print(f"{method} over {len(srs)} seeds: SR<0.75 {st.mean(srs):.2f} +- {st.stdev(srs):.2f} (mean +- std of the seeds' means)")
