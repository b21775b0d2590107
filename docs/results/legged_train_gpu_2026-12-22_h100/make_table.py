"""The tables of docs/results.md ("Policies trained on legs") from evals/*.json: mean +- std over the
three training seeds (100 trials each), and the seed-0 transfer cells (20 trials, bootstrap 95 %
intervals as ``studies.transfer``'s). Run from the repository root: python3 docs/results/legged_train_gpu_2026-12-22_h100/make_table.py"""

import json
import statistics as st
from pathlib import Path

import numpy as np

from studies.common import bootstrap_ci

here = Path(__file__).parent / "evals"
NAMES = {"colf": "CoLF", "colf_no_ce": "CoLF w/o CE", "mappo_aac": "MAPPO (AAC)"}


def ms(values):
    return f"{st.mean(values):.2f} +- {st.stdev(values):.2f}"


print("| method | start | env-steps per run | scenario | SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for tag, start in (("ft13", "shipped base checkpoint"), ("scratch", "scratch")):
    for m in NAMES:
        for sc in ("one_goal", "two_goal"):
            rows = [json.loads(p.read_text()) for s in range(3) if (p := here / f"{tag}_{m}_seed{s}_{sc}.json").exists()]
            if len(rows) < 3:
                continue
            steps = "13.57 M" if tag == "ft13" else "7.57-7.77 M"
            print(f"| {NAMES[m]} | {start} | {steps} | {sc} | {ms([r['sr_065'] for r in rows])} | {ms([r['sr_075'] for r in rows])} | "
                  f"{ms([r['ogd_mean'] for r in rows])} | {st.mean(r['fallen'] for r in rows):.2f} | "
                  f"{st.mean(r['robots_collided'] for r in rows):.2f} | {' / '.join(format(r['sr_075'], '.2f') for r in rows)} |")

print()
print("| controller | contact | scenario | SR<0.65 made on legged (seed 0, 20 trials) | OGD [m] | falls | robot collisions | contact losses |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for m in NAMES:
    for contact in ("attached", "free"):
        for sc in ("one_goal", "two_goal"):
            p = here / f"cell_{m}_seed0_{sc}_{contact}.json"
            if p.exists():
                r = json.loads(p.read_text())
                k = round(r["sr_065"] * r["trials"])  # the trials' successes: the bootstrap of the transfer study
                lo, hi = bootstrap_ci(np.r_[np.ones(k), np.zeros(r["trials"] - k)])
                print(f"| {m} | {contact} | {sc} | {r['sr_065']:.2f} [{lo:.2f}, {hi:.2f}] | {r['ogd_mean']:.2f} | {r['fallen']:.2f} | {r['robots_collided']:.2f} | {r['contact_losses_mean']:.2f} |")
