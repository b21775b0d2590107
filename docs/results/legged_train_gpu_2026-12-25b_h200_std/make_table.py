"""Issue 21: the three lr 3e-4 CoLF picks of ../legged_train_gpu_2026-12-25_h100_lr trained on with every actor's
exploration std set to 0.5 and no entropy bonus (arm "std"), and the same with lambda 0.3 (arm "ce03"), 4,096
environments x 24 steps, 1,150 s each on one H200. Readings: the selection set (one goal, free contact, 50 trials,
seed 200) on every 50th checkpoint, on the GPU host's CPU while the runs trained (r/selection/selection.json); each
run's pick among the fetched checkpoints (picks.json, pick_fetched.py) and its final, on the report sets (seeds
100-102, 100 trials each), here on the CPU (evals100/). Run from this folder: python3 make_table.py."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
prev = here.parent / "legged_train_gpu_2026-12-25_h100_lr"
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "fallen_leader", "fallen_follower", "robots_collided")
SAMPLES = 4096 * 24
# env-steps on legs of each run's start: the 2026-12-25 picks (that batch's table.txt).
START = {0: 99.6e6, 1: 75.3e6, 2: 79.9e6}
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

# the shipped pick (std seed 2, iteration 400 = colf_legged) on two goals under perception (perc/, builtin grounder, 20 trials a seed)
perc = sorted(f for f in (here / "perc").glob("*_two_goal_free_seed*_20.json") if f.stat().st_size)
if perc:
    ds = [json.loads(f.read_text().strip().splitlines()[-1]) for f in perc]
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
        d = json.loads(f.read_text().strip().splitlines()[-1])
        print(f.name, {k: v for k, v in d.items() if k not in ("checkpoint", "trials", "seed")})
