"""Issue 21: the three lambda 0.03 CoLF picks of ../legged_train_gpu_2026-12-25b_h200_std trained on with the
follower's leader-prediction loss fitted to the leader's executed (clipped) action (arm "clip", --ce-target clipped)
and, as the control, with the default sampled target (arm "samp"); the checkpoints' exploration std, no entropy
bonus, 4,096 environments x 24 steps, 850 s each on one H200. Readings: the selection set (one goal, free contact,
50 trials, seed 200) on every 50th checkpoint, on the GPU host's CPU while the runs trained
(r/selection/selection.json; every run's pick came back, picks.json); each run's pick and its final on the report
sets (seeds 100-102, 100 trials each), here on the CPU (evals100/). Run from this folder: python3 make_table.py."""
import statistics as st
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from studies.batch_table import last_json, print_batch  # noqa: E402

here = Path(__file__).parent
# env-steps on legs of each run's start: the 2026-12-25b picks (that batch's table.txt).
START = {0: 134.0e6, 1: 104.8e6, 2: 119.2e6}
print_batch(here, START)

# two goals under perception (builtin grounder, both robots perceiving, free contact, 20 trials a trial seed): this
# folder's perc/, with mappo_aac_legged's trial seeds 0-2 from ../legged_train_gpu_2026-12-25_h100_lr/perc/ (its pick
# there is the shipped mappo_aac_legged) and the previous colf_legged's from ../legged_train_gpu_2026-12-25b_h200_std/perc/
SETS = {"colf_legged (samp seed 2, iteration 350)": [here / "perc" / "colf_samp_seed2_it350_two_goal_free_seed{s}_20.json"],
        "clip seed 1, iteration 150": [here / "perc" / "colf_clip_seed1_it150_two_goal_free_seed{s}_20.json"],
        "mappo_aac_legged": [here.parent / "legged_train_gpu_2026-12-25_h100_lr" / "perc" / "mappo_aac_lr3e-4_seed0_it150_two_goal_free_seed{s}_20.json",
                             here / "perc" / "mappo_aac_legged_two_goal_free_seed{s}_20.json"],
        "previous colf_legged (std seed 2, iteration 400)": [here.parent / "legged_train_gpu_2026-12-25b_h200_std" / "perc" / "colf_std_seed2_it400_two_goal_free_seed{s}_20.json"]}
print()
for name, patterns in SETS.items():
    ds = {}
    for s in range(6):
        for pat in patterns:
            f = Path(str(pat).format(s=s))
            if f.exists() and f.stat().st_size:
                ds[s] = last_json(f)
    if not ds:
        continue
    sr = [d["sr_075"] for d in ds.values()]
    spread = st.stdev(sr) if len(sr) > 1 else 0.0
    print(f"{name}: two goals, perception, trial seeds {sorted(ds)} x 20: SR<0.75 {' / '.join(format(x, '.2f') for x in sr)} = "
          f"{st.mean(sr):.2f} +- {spread:.2f}; either landmark {st.mean(d['sr_any_075'] for d in ds.values()):.2f}, "
          f"falls {st.mean(d['fallen'] for d in ds.values()):.2f}, robot collisions {st.mean(d['robots_collided'] for d in ds.values()):.2f}")

# the same two checkpoints with the leader given the true object and goal (--leader-perception oracle), trial seeds 0-1
print()
for name in ("colf_legged", "mappo_aac_legged"):
    ds = [last_json(here / "perc_leader_oracle" / f"{name}_two_goal_free_seed{s}_20.json") for s in (0, 1)]
    print(f"{name}, leader oracle: two goals, perception, trial seeds [0, 1] x 20: SR<0.75 {' / '.join(format(d['sr_075'], '.2f') for d in ds)} = "
          f"{st.mean(d['sr_075'] for d in ds):.2f}; either landmark {st.mean(d['sr_any_075'] for d in ds):.2f}, falls {st.mean(d['fallen'] for d in ds):.2f}")

# the follower's prediction of its leader's executed action (prediction/, leader_prediction.py of the batch before)
print()
for f in sorted((here / "prediction").glob("*.json")):
    if f.stat().st_size:
        d = last_json(f)
        print(f.name, {k: v for k, v in d.items() if k not in ("checkpoint", "trials", "seed")})
