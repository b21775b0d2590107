"""Issue 21: CoLF on legs with more environments per run, so more env-steps in the same wall clock: 1,024 and
2,048 environments x 24 steps (this folder, seeds 0-2, one batch on one card, 800 s each) against the refit
batch's 256 x 24 (../legged_train_gpu_2026-12-24_h200, seeds 0-2, 840 s each); otherwise the same recipe. Each
run's pick on the selection set (one goal, free contact, 50 trials, seed 200; every 50th checkpoint here, every
100th there), evaluated on the report sets (100 trials each, seeds 100-102). Run from this folder: python3 make_table.py."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
base_dir = here.parent / "legged_train_gpu_2026-12-24_h200"
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided")


def rows_here():
    for run, r in json.loads((here / "selection.json").read_text())["runs"].items():
        envs = int(run.split("_n", 1)[1].split("_", 1)[0])
        yield f"{envs} x 24 (this batch)", run, envs, r["best"][0], r["report"]["iteration"], r["report"]["per_seed"]


def rows_base():
    for run, r in json.loads((base_dir / "selection.json").read_text())["runs"].items():
        if not run.startswith("colf_"):
            continue
        it = r["best"][0]["iteration"]
        per_seed = [json.loads((base_dir / "evals100" / f"{run}_it{it}_s{s}.json").read_text()) for s in (100, 101, 102)]
        yield "256 x 24 (refit batch, 00:34)", run, 256, r["best"][0], it, per_seed


print("| arm | run | pick: iteration (env-steps) | selection SR<0.75 | SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
summary = {}
for arm, run, envs, best, it, per_seed in sorted([*rows_base(), *rows_here()], key=lambda r: (r[2], r[1])):
    mean = {k: st.mean(p[k] for p in per_seed) for k in keys}
    summary.setdefault(arm, []).append((mean["sr_075"], mean["fallen"], mean["robots_collided"]))
    print(f"| {arm} | {run} | {it} ({it * envs * 24 / 1e6:.2f} M) | {best['sr_075']:.2f} | {mean['sr_065']:.2f} | {mean['sr_075']:.2f} | "
          f"{mean['ogd_mean']:.2f} | {mean['fallen']:.2f} | {mean['robots_collided']:.2f} | "
          f"{' / '.join(format(p['sr_075'], '.2f') for p in per_seed)} |")
print()
for arm, v in summary.items():
    srs, falls, hits = zip(*v)
    print(f"{arm}: SR<0.75 {st.mean(srs):.2f} +- {st.stdev(srs):.2f} over {len(srs)} seeds, falls {st.mean(falls):.2f}, "
          f"robot collisions {st.mean(hits):.2f}")
