"""Build docs/results.md's issue-19 `paper` table: the ground-truth rows of the 2-core CPU run of
2026-12-17 (docs/results/paper_issue19_2026-12-17/ground_truth/, 3 x 100 trials) and the perceiving
rows of this folder's H100 run of 2026-12-22 (paper_rows.jsonl: `python3 -m studies.gpu_paper_perception
OUT --budget-s 300`). Run from the repository root:
python3 docs/results/gpu_2026-12-22_h100/paper_perception/make_table.py"""
import csv
import json
from collections import defaultdict
from pathlib import Path

here = Path(__file__).parent
gt_csv = Path("docs/results/paper_issue19_2026-12-17/ground_truth/paper_table.csv")
rows = {}
for r in csv.DictReader(open(gt_csv)):
    rows[(r["method"], "ground truth", "fast", r["scenario"])] = {k: (float(v) if k.endswith(("_mean", "_std")) else v) for k, v in r.items()} | {
        "device": "CPU", "cells": "3 x 100"}
for line in open(here / "paper_rows.jsonl"):
    r = json.loads(line)
    execution = r["execution"].replace("_", " ")
    rows[(r["method"], execution, r["camera"], r["scenario"])] = r | {"device": "H100", "cells": f"{r['seeds']} x 100"}
# goal search times per robot, mean over trial sets (perception only)
search = defaultdict(list)
for line in open(here / "paper_seeds.jsonl"):
    r = json.loads(line)
    search[(r["method"], r["execution"], r["camera"], r["scenario"])].append((r.get("leader_goal_search_s"), r.get("follower_goal_search_s")))

methods = ["MAPPO", "MAPPO (AAC)", "CoLF w/o AAC", "CoLF w/o CE", "CoLF"]
executions = [("ground truth", "fast"), ("perception", "fast"), ("perception", "paper"), ("leader oracle", "fast"), ("leader oracle", "paper")]


def cell(r, key):
    return f"{r[key + '_mean']:.2f} +- {r[key + '_std']:.2f}" if int(r["seeds"]) > 1 else f"{r[key + '_mean']:.2f}"


out = ["| method | execution | camera | device | trials per cell | one_goal SR<0.65 | SR<0.75 | OGD [m] | two_goal SR<0.65 | SR<0.75 | OGD [m] "
       "| two_goal SR<0.75, any landmark | robot-robot collisions one / two goals |",
       "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
for m in methods:
    for e, cam in executions:
        one, two = rows.get((m, e, cam, "one_goal")), rows.get((m, e, cam, "two_goal"))
        if not one and not two:
            continue
        ref = one or two
        c1 = [cell(one, k) for k in ("sr_065", "sr_075", "ogd_mean")] if one else ["not run"] * 3
        c2 = [cell(two, k) for k in ("sr_065", "sr_075", "ogd_mean")] + [cell(two, "sr_any_075")] if two else ["not run"] * 4
        col = " / ".join(f"{float(r['robots_collided_mean']):.2f}" if r else "-" for r in (one, two))
        out.append(f"| {m} | {e} | {cam} | {ref['device']} | {ref['cells']} | " + " | ".join(c1 + c2) + f" | {col} |")
out.append("| CoLF (paper, Table II / III) | paper's execution | 1280 x 720 | | | 0.44 | 0.76 | 0.80 | 0.59 | 0.79 | 0.78 | | |")
out.append("| MAPPO (AAC) (paper, Table II / III) | paper's execution | 1280 x 720 | | | 0.35 | 0.71 | 1.02 | 0.17 | 0.29 | 1.31 | | |")
print("\n".join(out))
print()
print("| method | execution | scenario | leader goal search [s] | follower goal search [s] |")
print("| --- | --- | --- | --- | --- |")
for m in methods:
    for e in ("perception",):
        for s in ("one_goal", "two_goal"):
            v = search.get((m, e, "96x56", s))
            if v:
                lead = sum(a for a, _ in v) / len(v)
                fol = [b for _, b in v if b is not None]
                print(f"| {m} | {e} | {s} | {lead:.2f} | {sum(fol) / len(fol):.2f} |" if fol else f"| {m} | {e} | {s} | {lead:.2f} | never |")
