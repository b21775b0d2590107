"""Issue 21: CoLF and MAPPO (AAC) fine-tuned on legs at one budget (4,096 environments x 24 steps, 1,250 s each, seeds
0-2, one batch on one H100). Two readings of each run:
- the selection set (one goal, free contact, 50 trials, seed 200) on every 50th checkpoint, scored on the GPU host's
  CPU while the runs trained (selection.json; the host's report-set evaluations did not finish inside the device time);
- each run's final checkpoint (iteration 563-573, no choice made), evaluated here on the CPU on the selection set
  (evals_s200/) and on the report sets (evals100/: 100 trials each, seeds 100-102);
- the finals on two goals under perception (perc/: builtin grounder, both robots perceiving, 20 trials, seed 0).
- cross-play (cross/, cross_play.py): CoLF's leader actor with MAPPO (AAC)'s follower actor of the same seed, and the
  other way round, 3 x 100 trials.
Run from this folder: python3 make_table.py."""
import json
import statistics as st
from pathlib import Path

here = Path(__file__).parent
keys = ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided")
runs = json.loads((here / "selection.json").read_text())["runs"]

print("| run | final: iteration (env-steps) | best every-50th on the selection set (iteration) | final on the selection set | "
      "SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
summary = {}
for run in sorted(runs):
    log = json.loads((here / f"train_{run}.log").read_text().strip().splitlines()[-1])
    best = runs[run]["best"][0]
    sel = json.loads((here / "evals_s200" / f"{run}_seed200.json").read_text())
    per_seed = [json.loads((here / "evals100" / f"{run}_seed{s}.json").read_text()) for s in (100, 101, 102)]
    mean = {k: st.mean(p[k] for p in per_seed) for k in keys}
    summary.setdefault(run.split("_n4096")[0], []).append((mean["sr_075"], mean["sr_065"], mean["fallen"], mean["robots_collided"]))
    print(f"| {run} | {log['iteration']} ({log['env_steps'] / 1e6:.1f} M) | {best['sr_075']:.2f} ({best['iteration']}) | "
          f"{sel['sr_075']:.2f} | {mean['sr_065']:.2f} | {mean['sr_075']:.2f} | {mean['ogd_mean']:.2f} | {mean['fallen']:.2f} | "
          f"{mean['robots_collided']:.2f} | {' / '.join(format(p['sr_075'], '.2f') for p in per_seed)} |")
print()
for method, v in summary.items():
    sr75, sr65, falls, hits = zip(*v)
    print(f"{method}: SR<0.75 {st.mean(sr75):.2f} +- {st.stdev(sr75):.2f} over {len(sr75)} seeds (SR<0.65 "
          f"{st.mean(sr65):.2f}), falls {st.mean(falls):.2f}, robot collisions {st.mean(hits):.2f}")

# Two goals under perception (builtin grounder, both robots perceiving, fast camera, free contact, 20 trials, seed 0),
# each run's final checkpoint (perc/, evaluated here on the CPU).
perc = sorted((here / "perc").glob("*_two_goal_free_seed0_20.json"))
if perc:
    print()
    print("| run | SR<0.65 | SR<0.75 | either landmark SR<0.75 | OGD [m] | falls | robot collisions |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    by_method = {}
    for f in perc:
        d = json.loads(f.read_text())
        run = f.name.split("_two_goal")[0]
        by_method.setdefault(run.split("_n4096")[0], []).append((d["sr_075"], d["sr_any_075"]))
        print(f"| {run} | {d['sr_065']:.2f} | {d['sr_075']:.2f} | {d['sr_any_075']:.2f} | {d['ogd_mean']:.2f} | {d['fallen']:.2f} | "
              f"{d['robots_collided']:.2f} |")
    print()
    for method, v in by_method.items():
        sr, either = zip(*v)
        print(f"{method}, two goals, perception: SR<0.75 {st.mean(sr):.2f} +- {st.stdev(sr):.2f} over {len(sr)} seeds "
              f"(either landmark {st.mean(either):.2f})")

# Cross-play (cross_play.py): one run's leader actor with another run's follower actor, same training seed, one goal,
# free contact, 3 x 100 trials (cross/L_<leader run>__F_<follower run>__s<seed>.json; the self pairs are evals100/).
cross = sorted((here / "cross").glob("L_*__F_*__s*.json"))
if cross:
    pairs = {}
    for f in cross:
        d = json.loads(f.read_text())
        lead, follow = f.stem.split("__")[0][2:], f.stem.split("__")[1][2:]
        pairs.setdefault((lead, follow), []).append(d)
    print()
    print("| leader actor | follower actor | SR<0.65 | SR<0.75 | falls | robot collisions | SR<0.75 per seed 100 / 101 / 102 |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for (lead, follow), ds in sorted(pairs.items(), key=lambda kv: (kv[0][0].split("_seed")[1], kv[0][0])):
        if lead == follow:
            continue
        ds = sorted(ds, key=lambda d: d["seed"])
        m = {k: st.mean(d[k] for d in ds) for k in ("sr_065", "sr_075", "fallen", "robots_collided")}
        print(f"| {lead} | {follow} | {m['sr_065']:.2f} | {m['sr_075']:.2f} | {m['fallen']:.2f} | {m['robots_collided']:.2f} | "
              f"{' / '.join(format(d['sr_075'], '.2f') for d in ds)} |")
