"""Each run's pick among the checkpoints that came back from the card (iterations 250-500; the card's time ran out
before the host's selection had packed its own picks, and iterations 50-200 were not fetched): the selection
study's ranking (SR<0.75 on the selection set, then fewer falls, then the later iteration), restricted to those.
Writes picks.json; run from this folder."""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from studies.select_checkpoints import ranking  # noqa: E402

FETCHED_FROM = 250  # the every-50th checkpoints that came back: iterations 250-500 (ckpt/, not kept in the tree)
sel = json.load(open("r/selection/selection.json"))
picks = {}
for run, r in sel["runs"].items():
    rows = [e for e in r["evaluations"] if e["iteration"] >= FETCHED_FROM]
    best = ranking(rows)[0]
    overall = r["best"][0]
    picks[run] = {"iteration": best["iteration"], "sr_075": best["sr_075"], "fallen": best["fallen"],
                  "checkpoint": f"ckpt/{run}/model_{best['iteration']:06d}.pt",
                  "host_pick_iteration": overall["iteration"], "host_pick_sr_075": overall["sr_075"]}
    print(run, picks[run])
json.dump(picks, open("picks.json", "w"), indent=1)
