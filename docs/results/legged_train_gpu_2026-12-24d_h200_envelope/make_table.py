"""Issue 21: the action map on legs, envelope (this folder) against clip (../legged_train_gpu_2026-12-24_h200, the same
recipe and budget otherwise). Each run's pick on the selection set (every 100th checkpoint, one goal, free contact,
50 trials, seed 200), evaluated on the report sets (100 trials each, seeds 100-102). Run from this folder:
python3 make_table.py."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
clip_dir = here.parent / "legged_train_gpu_2026-12-24_h200"
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided")


def envelope_rows():
    for run, r in json.loads((here / "selection.json").read_text())["runs"].items():
        rep = r["report"]
        yield run.replace("_env", ""), r["best"][0], rep["iteration"], rep["per_seed"]


def clip_rows():
    for run, r in json.loads((clip_dir / "selection.json").read_text())["runs"].items():
        it = r["best"][0]["iteration"]
        per_seed = [json.loads((clip_dir / "evals100" / f"{run}_it{it}_s{s}.json").read_text()) for s in (100, 101, 102)]
        yield run, r["best"][0], it, per_seed


print("| action map | run | pick: iteration (env-steps) | selection SR<0.75 | SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
summary = {}
for name, rows in (("clip", clip_rows()), ("envelope", envelope_rows())):
    for run, best, it, per_seed in sorted(rows):
        mean = {k: st.mean(p[k] for p in per_seed) for k in keys}
        summary.setdefault((run.rsplit("_seed", 1)[0], name), []).append(mean["sr_075"])
        print(f"| {name} | {run} | {it} ({it * 6144 / 1e6:.2f} M) | {best['sr_075']:.2f} | {mean['sr_065']:.2f} | {mean['sr_075']:.2f} | "
              f"{mean['ogd_mean']:.2f} | {mean['fallen']:.2f} | {mean['robots_collided']:.2f} | "
              f"{' / '.join(format(p['sr_075'], '.2f') for p in per_seed)} |")
print()
for (method, name), srs in sorted(summary.items()):
    print(f"{method}, {name}: SR<0.75 {st.mean(srs):.2f} +- {st.stdev(srs):.2f} over {len(srs)} seeds (mean +- std of the seeds' means)")
