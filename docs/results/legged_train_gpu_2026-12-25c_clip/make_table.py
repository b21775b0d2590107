"""Issue 21: the three lambda 0.03 CoLF picks of ../legged_train_gpu_2026-12-25b_h200_std trained on with the
follower's leader-prediction loss fitted to the leader's executed (clipped) action (arm "clip", --ce-target clipped)
and, as the control, with the default sampled target (arm "samp"); the checkpoints' exploration std, no entropy
bonus, 4,096 environments x 24 steps, 850 s each on one H200. Readings: the selection set (one goal, free contact,
50 trials, seed 200) on every 50th checkpoint, on the GPU host's CPU while the runs trained
(r/selection/selection.json; every run's pick came back, picks.json); each run's pick and its final on the report
sets (seeds 100-102, 100 trials each), here on the CPU (evals100/). Run from this folder: python3 make_table.py."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "fallen_leader", "fallen_follower", "robots_collided")
SAMPLES = 4096 * 24
# env-steps on legs of each run's start: the 2026-12-25b picks (that batch's table.txt).
START = {0: 134.0e6, 1: 104.8e6, 2: 119.2e6}
picks = json.loads((here / "picks.json").read_text())
sel = json.loads((here / "r" / "selection" / "selection.json").read_text())["runs"]


def load(name):
    out = []
    for s in (100, 101, 102):
        f = here / "evals100" / f"{name}_s{s}.json"
        if not (f.exists() and f.stat().st_size):
            return None
        out.append(json.loads(f.read_text().strip().splitlines()[-1]))
    return out


def mean(ds):
    return {k: st.mean(d[k] for d in ds) for k in keys}


print("| run | start (env-steps on legs) | pick: iteration (env-steps on legs) | selection set | SR<0.65 | SR<0.75 | OGD [m] | "
      "falls (leader / follower) | robot collisions | SR<0.75 per seed 100 / 101 / 102 | final: iteration (env-steps) | final, SR<0.75 (per seed) | final, falls |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
groups = {}
for run, p in sorted(picks.items()):
    seed = int(run.rsplit("_seed", 1)[1])
    log = json.loads((here / "r" / f"train_{run}.log").read_text().strip().splitlines()[-1])
    pk, fn = load(f"pick_{run}_it{p['iteration']}"), load(f"final_{run}")
    if pk is None:
        continue
    m = mean(pk)
    groups.setdefault(("pick", run.rsplit("_seed", 1)[0]), []).append(m)
    ftxt, ffall = "-", "-"
    if fn is not None:
        fm = mean(fn)
        groups.setdefault(("final", run.rsplit("_seed", 1)[0]), []).append(fm)
        ftxt = f"{fm['sr_075']:.2f} ({' / '.join(format(d['sr_075'], '.2f') for d in fn)})"
        ffall = f"{fm['fallen']:.2f}"
    print(f"| {run} | {START[seed] / 1e6:.1f} M | {p['iteration']} ({(START[seed] + p['iteration'] * SAMPLES) / 1e6:.1f} M) | "
          f"{p['sr_075']:.2f} | {m['sr_065']:.2f} | {m['sr_075']:.2f} | {m['ogd_mean']:.2f} | {m['fallen']:.2f} "
          f"({m['fallen_leader']:.2f} / {m['fallen_follower']:.2f}) | {m['robots_collided']:.2f} | "
          f"{' / '.join(format(d['sr_075'], '.2f') for d in pk)} | {log['iteration']} ({(START[seed] + log['env_steps']) / 1e6:.1f} M) | "
          f"{ftxt} | {ffall} |")
print()
for (label, group), v in sorted(groups.items()):
    sr = [x["sr_075"] for x in v]
    spread = f" +- {st.stdev(sr):.2f}" if len(sr) > 1 else ""
    print(f"{label}, {group}: SR<0.75 {st.mean(sr):.2f}{spread} over {len(sr)} seed(s) (SR<0.65 "
          f"{st.mean(x['sr_065'] for x in v):.2f}), falls {st.mean(x['fallen'] for x in v):.2f} (follower "
          f"{st.mean(x['fallen_follower'] for x in v):.2f}), robot collisions {st.mean(x['robots_collided'] for x in v):.2f}")

# the training curves' ends: exploration std, leader-prediction loss, box reward, approx-KL (runs/*/scalars.jsonl)
print()
for run in sorted(picks):
    rows = [json.loads(line) for line in (here / "runs" / run / "scalars.jsonl").read_text().splitlines()]
    a, b = rows[0], rows[-1]
    print(f"{run}: std leader {a['policy/std_leader']:.2f} -> {b['policy/std_leader']:.2f}, follower {a['policy/std_follower']:.2f} -> "
          f"{b['policy/std_follower']:.2f}; L_CE {a['loss/cross_entropy']:.2f} -> {b['loss/cross_entropy']:.2f} nats; r_obj per step "
          f"{a['step/r_obj']:.2f} -> {b['step/r_obj']:.2f}; approx-KL median leader "
          f"{st.median(r['policy/approx_kl_leader'] for r in rows):.4f}, follower {st.median(r['policy/approx_kl_follower'] for r in rows):.4f}")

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
                ds[s] = json.loads(f.read_text().strip().splitlines()[-1])
    if not ds:
        continue
    sr = [d["sr_075"] for d in ds.values()]
    spread = st.stdev(sr) if len(sr) > 1 else 0.0
    print(f"{name}: two goals, perception, trial seeds {sorted(ds)} x 20: SR<0.75 {' / '.join(format(x, '.2f') for x in sr)} = "
          f"{st.mean(sr):.2f} +- {spread:.2f}; either landmark {st.mean(d['sr_any_075'] for d in ds.values()):.2f}, "
          f"falls {st.mean(d['fallen'] for d in ds.values()):.2f}, robot collisions {st.mean(d['robots_collided'] for d in ds.values()):.2f}")

# the follower's prediction of its leader's executed action (prediction/, leader_prediction.py of the batch before)
print()
for f in sorted((here / "prediction").glob("*.json")):
    if f.stat().st_size:
        d = json.loads(f.read_text().strip().splitlines()[-1])
        print(f.name, {k: v for k, v in d.items() if k not in ("checkpoint", "trials", "seed")})
