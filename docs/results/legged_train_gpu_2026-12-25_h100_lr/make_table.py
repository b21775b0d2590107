"""Issue 21: CoLF and MAPPO (AAC) on legs trained on from the 56 M-step finals of ../legged_train_gpu_2026-12-24h_h100_aac
(4,096 environments x 24 steps, 1,100 s each on one H100, fresh optimiser), at lr 1e-4 and 3e-4. Three readings:
- the selection set (one goal, free contact, 50 trials, seed 200) on every 50th checkpoint, scored on the GPU host's CPU
  while the runs trained, and each run's rank-1 pick on the report sets (seeds 100-102, 100 trials each), also on the
  host (selection/selection.json);
- each run's final checkpoint (no choice made) on the report sets, evaluated here on the CPU (evals100/);
- the picks on two goals under perception (perc/: builtin grounder, both robots perceiving, 20 trials, seed 0), here.
Run from this folder: python3 make_table.py."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
prev = here.parent / "legged_train_gpu_2026-12-24h_h100_aac"
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided")
runs = json.loads((here / "selection" / "selection.json").read_text())["runs"]
SAMPLES = 4096 * 24


def start_env_steps(run: str) -> float:
    """env-steps of the final this run started from (the 2026-12-24h batch's, same method and seed)."""
    method, seed = run.split("_lr")[0], run.rsplit("_seed", 1)[1]
    return json.loads((prev / f"train_{method}_n4096_seed{seed}.log").read_text().strip().splitlines()[-1])["env_steps"]


def per_seed_mean(per_seed):
    return {k: st.mean(p[k] for p in per_seed) for k in keys}


print("| run | start: env-steps of the 2026-12-24h final | pick: iteration (env-steps on legs in all) | pick, selection set | "
      "SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 | final: iteration (env-steps) | final, SR<0.75 (per seed) |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
picks, finals = {}, {}
for run in sorted(runs):
    r = runs[run]
    log = json.loads((here / f"train_{run}.log").read_text().strip().splitlines()[-1])
    s0 = start_env_steps(run)
    best, rep = r["best"][0], r["report"]
    m = per_seed_mean(rep["per_seed"])
    group = run.rsplit("_seed", 1)[0]
    picks.setdefault(group, []).append(m)
    fin = [here / "evals100" / f"final_{run}_seed{s}.json" for s in (100, 101, 102)]
    if all(f.exists() and f.stat().st_size for f in fin):
        fin = [json.loads(f.read_text().strip().splitlines()[-1]) for f in fin]
        fm = per_seed_mean(fin)
        finals.setdefault(group, []).append(fm)
        ftxt = f"{fm['sr_075']:.2f} ({' / '.join(format(p['sr_075'], '.2f') for p in fin)})"
    else:
        ftxt = "-"
    print(f"| {run} | {s0 / 1e6:.1f} M | {best['iteration']} ({(s0 + best['iteration'] * SAMPLES) / 1e6:.1f} M) | "
          f"{best['sr_075']:.2f} | {m['sr_065']:.2f} | {m['sr_075']:.2f} | {m['ogd_mean']:.2f} | {m['fallen']:.2f} | "
          f"{m['robots_collided']:.2f} | {' / '.join(format(p['sr_075'], '.2f') for p in rep['per_seed'])} | "
          f"{log['iteration']} ({(s0 + log['env_steps']) / 1e6:.1f} M) | {ftxt} |")
print()
for label, table in (("pick", picks), ("final", finals)):
    for group, v in sorted(table.items()):
        sr = [x["sr_075"] for x in v]
        spread = f" +- {st.stdev(sr):.2f}" if len(sr) > 1 else ""
        print(f"{label}, {group}: SR<0.75 {st.mean(sr):.2f}{spread} over {len(sr)} seed(s) (SR<0.65 "
              f"{st.mean(x['sr_065'] for x in v):.2f}), falls {st.mean(x['fallen'] for x in v):.2f}, "
              f"robot collisions {st.mean(x['robots_collided'] for x in v):.2f}")

# The host's report-set figures against this CPU's for the same checkpoint and trial set (evals_here/, seed 100).
for f in sorted(f for f in (here / "evals_here").glob("*_seed100.json") if f.stat().st_size):
    d = json.loads(f.read_text().strip().splitlines()[-1])
    run = f.name.split("_it")[0]
    host = runs[run]["report"]["per_seed"][0]
    print(f"{f.name}: here SR<0.75 {d['sr_075']:.2f}, falls {d['fallen']:.2f}; host {host['sr_075']:.2f}, falls {host['fallen']:.2f}")

perc = sorted(f for f in (here / "perc").glob("*_two_goal_free_seed*_20.json") if f.stat().st_size)
if perc:
    print()
    print("| pick | trial seed | SR<0.65 | SR<0.75 | either landmark SR<0.75 | OGD [m] | falls | robot collisions |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    seed0, by_pick = {}, {}
    for f in perc:
        d = json.loads(f.read_text().strip().splitlines()[-1])
        run, tseed = f.name.split("_two_goal")[0], int(f.name.split("_seed")[-1].split("_")[0])
        if tseed == 0:
            seed0.setdefault(run.split("_lr")[0], []).append((d["sr_075"], d["sr_any_075"]))
        by_pick.setdefault(run, []).append((d["sr_075"], d["sr_any_075"], d["fallen"]))
        print(f"| {run} | {tseed} | {d['sr_065']:.2f} | {d['sr_075']:.2f} | {d['sr_any_075']:.2f} | {d['ogd_mean']:.2f} | "
              f"{d['fallen']:.2f} | {d['robots_collided']:.2f} |")
    print()
    for method, v in seed0.items():
        sr, either = zip(*v)
        spread = f" +- {st.stdev(sr):.2f}" if len(sr) > 1 else ""
        print(f"{method}, two goals, perception, trial seed 0: SR<0.75 {st.mean(sr):.2f}{spread} over {len(sr)} pick(s) "
              f"(either landmark {st.mean(either):.2f})")
    for run, v in by_pick.items():
        if len(v) > 1:
            sr, either, falls = zip(*v)
            print(f"{run}, two goals, perception, {len(v)} trial seeds x 20: SR<0.75 {st.mean(sr):.2f} +- {st.stdev(sr):.2f} "
                  f"(either landmark {st.mean(either):.2f}, falls {st.mean(falls):.2f})")

# Cross-play of the two shipped picks (cross/: ../legged_train_gpu_2026-12-24h_h100_aac/cross_play.py, one run's leader
# actor with the other's follower actor, one goal, free contact, 3 x 100 trials; CoLF's training seed 2, MAPPO (AAC)'s 0).
cross = sorted(f for f in (here / "cross").glob("L_*__F_*__s*.json") if f.stat().st_size)
if cross:
    pairs = {}
    for f in cross:
        d = json.loads(f.read_text().strip().splitlines()[-1])
        pairs.setdefault((f.stem.split("__")[0][2:], f.stem.split("__")[1][2:]), []).append(d)
    print()
    print("| leader actor | follower actor | SR<0.65 | SR<0.75 | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for (lead, follow), ds in sorted(pairs.items()):
        ds = sorted(ds, key=lambda d: d["seed"])
        m = {k: st.mean(d[k] for d in ds) for k in ("sr_065", "sr_075", "fallen", "robots_collided")}
        print(f"| {lead} | {follow} | {m['sr_065']:.2f} | {m['sr_075']:.2f} | {m['fallen']:.2f} | {m['robots_collided']:.2f} | "
              f"{' / '.join(format(d['sr_075'], '.2f') for d in ds)} |")

# Which robot fell (falls/: the same four pairs through cross_play.py after colf-mb eval gained fallen_leader /
# fallen_follower; the self pairs are the shipped checkpoints as trained), 3 x 100 trials, here on the CPU.
falls = sorted(f for f in (here / "falls").glob("L_*__F_*__s*.json") if f.stat().st_size)
if falls:
    pairs = {}
    for f in falls:
        d = json.loads(f.read_text().strip().splitlines()[-1])
        pairs.setdefault((f.stem.split("__")[0][2:], f.stem.split("__")[1][2:]), []).append(d)
    print()
    print("| leader actor | follower actor | SR<0.75 | a robot fell | the leader fell | the follower fell | robot collisions | trials |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for (lead, follow), ds in sorted(pairs.items()):
        m = {k: st.mean(d[k] for d in ds) for k in ("sr_075", "fallen", "fallen_leader", "fallen_follower", "robots_collided")}
        print(f"| {lead} | {follow} | {m['sr_075']:.2f} | {m['fallen']:.2f} | {m['fallen_leader']:.2f} | {m['fallen_follower']:.2f} | "
              f"{m['robots_collided']:.2f} | {len(ds)} x 100 |")
