"""SR<0.75 and falls against iteration for the 2026-12-24 H200 fine-tunes on legs (selection.json: every 100th
checkpoint, one goal, free contact, 50 trials at evaluation seed 200, the host's CPU). Run from this folder:
python3 make_plot.py (writes selection_curves.png)."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
runs = json.loads((here / "selection.json").read_text())["runs"]
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
for run, data in sorted(runs.items()):
    rows = sorted((e["iteration"], e["sr_075"], e["fallen"]) for e in data["evaluations"])
    it, sr, fall = zip(*rows)
    style = "-" if run.startswith("colf") else "--"
    a.plot(it, sr, style, marker=".", label=run)
    b.plot(it, fall, style, marker=".", label=run)
a.axhline(0.76, color="r", ls=":", lw=1, label="issue 21 target (3 x 100 trials)")
a.set(xlabel="iteration (6,144 env-steps each)", ylabel="SR<0.75, one goal, free", ylim=(0, 1),
      title="50 trials, seed 200 (selection set)")
b.set(xlabel="iteration (6,144 env-steps each)", ylabel="fraction of trials ending in a fall", ylim=(0, 1), title="falls")
a.legend(fontsize=7)
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
