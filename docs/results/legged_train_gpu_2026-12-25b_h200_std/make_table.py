"""Issue 21: the three lr 3e-4 CoLF picks of ../legged_train_gpu_2026-12-25_h100_lr trained on with every actor's
exploration std set to 0.5 and no entropy bonus (arm "std"), and the same with lambda 0.3 (arm "ce03"), 4,096
environments x 24 steps, 1,150 s each on one H200. Readings: the selection set (one goal, free contact, 50 trials,
seed 200) on every 50th checkpoint, on the GPU host's CPU while the runs trained (r/selection/selection.json); each
run's pick among the fetched checkpoints (picks.json, pick_fetched.py) and its final, on the report sets (seeds
100-102, 100 trials each), here on the CPU (evals100/). Run from this folder: python3 make_table.py."""
import statistics as st
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from studies.batch_table import last_json, print_batch  # noqa: E402

here = Path(__file__).parent
# env-steps on legs of each run's start: the 2026-12-25 picks (that batch's table.txt).
START = {0: 99.6e6, 1: 75.3e6, 2: 79.9e6}
print_batch(here, START)

# the shipped pick (std seed 2, iteration 400 = colf_legged) on two goals under perception (perc/, builtin grounder, 20 trials a seed)
perc = sorted(f for f in (here / "perc").glob("*_two_goal_free_seed*_20.json") if f.stat().st_size)
if perc:
    ds = [last_json(f) for f in perc]
    print()
    for f, d in zip(perc, ds):
        print(f"{f.name}: SR<0.65 {d['sr_065']:.2f}, SR<0.75 {d['sr_075']:.2f}, either landmark {d['sr_any_075']:.2f}, "
              f"falls {d['fallen']:.2f}, robot collisions {d['robots_collided']:.2f}")
    sr = [d["sr_075"] for d in ds]
    print(f"two goals, perception, {len(ds)} trial seeds x 20: SR<0.75 {st.mean(sr):.2f} +- {st.stdev(sr) if len(sr) > 1 else 0:.2f} "
          f"(either landmark {st.mean(d['sr_any_075'] for d in ds):.2f}, falls {st.mean(d['fallen'] for d in ds):.2f})")

# the actors' mean actions against the clip, the follower's prediction, and the fresh fits (prediction/)
print()
for f in sorted((here / "prediction").glob("*.json")):
    if f.stat().st_size:
        d = last_json(f)
        print(f.name, {k: v for k, v in d.items() if k not in ("checkpoint", "trials", "seed")})
