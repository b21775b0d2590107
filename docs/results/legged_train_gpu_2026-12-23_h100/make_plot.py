"""SR<0.75 and falls against iteration for the 2026-12-23 H100 fine-tunes on legs (every 50th checkpoint,
one goal, free contact, 50 trials at evaluation seed 200 on the host's CPU), beside the shipped colf_legged
on the same trial set. Run from this folder: python3 make_plot.py (writes selection_curves.png)."""
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
curves: dict[str, list[tuple[int, float, float]]] = {}
for f in sorted((here / "evals_s200").glob("*_s200.json")):
    m = re.match(r"(.+)_(\d{5})_s200\.json", f.name)
    if not m:
        continue
    d = json.loads(f.read_text())
    curves.setdefault(m[1], []).append((int(m[2]), d["sr_075"], d["fallen"]))
shipped = json.loads((here / "evals_s200" / "shipped_colf_legged_s200.json").read_text())
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
for run, rows in sorted(curves.items()):
    rows.sort()
    it, sr, fall = zip(*rows)
    a.plot(it, sr, marker=".", label=run)
    b.plot(it, fall, marker=".", label=run)
a.axhline(shipped["sr_075"], color="k", ls="--", lw=1, label="shipped colf_legged (CPU, 9.85 M)")
a.axhline(0.76, color="r", ls=":", lw=1, label="issue 21 target (3 x 100 trials)")
a.set(xlabel="iteration (6,144 env-steps each)", ylabel="SR<0.75, one goal, free", ylim=(0, 1),
      title="50 trials, seed 200 (selection set)")
b.axhline(shipped["fallen"], color="k", ls="--", lw=1)
b.set(xlabel="iteration (6,144 env-steps each)", ylabel="fraction of trials ending in a fall", ylim=(0, 1), title="falls")
a.legend(fontsize=7)
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
print({run: max(r[1] for r in rows) for run, rows in curves.items()})
