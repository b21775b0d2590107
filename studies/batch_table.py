"""The table of one GPU training batch on legs, as its results folder's ``make_table.py`` prints it.

A batch folder (``docs/results/legged_train_gpu_*``) holds ``picks.json`` (each run's pick: iteration and
selection-set figures), ``r/train_<run>.log`` (the training's last line: iteration and env-steps),
``evals100/{pick_<run>_it<iteration>,final_<run>}_s<seed>.json`` (``colf-mb eval --json`` on the report sets, seeds
100-102) and ``runs/<run>/scalars.jsonl`` (the learning curves). :func:`print_batch` prints the runs' table, each
arm's mean +- std over its seeds (a run is ``<arm>_seed<seed>``), and the curves' ends.
"""

from __future__ import annotations

import json
import math
import statistics as st
from pathlib import Path

KEYS = ("sr_065", "sr_075", "ogd_mean", "fallen", "fallen_leader", "fallen_follower", "robots_collided")
REPORT_SEEDS = (100, 101, 102)


def last_json(path: Path) -> dict:
    """The JSON object on a file's last line: what ``colf-mb eval --json`` and ``colf-mb train`` end with (earlier
    lines may hold warnings)."""
    return json.loads(path.read_text().strip().splitlines()[-1])


def load_report(folder: Path, name: str) -> list[dict] | None:
    """The report sets' evaluations of ``name`` (``evals100/<name>_s<seed>.json``), or None if one is missing."""
    out = []
    for s in REPORT_SEEDS:
        f = folder / "evals100" / f"{name}_s{s}.json"
        if not (f.exists() and f.stat().st_size):
            return None
        out.append(last_json(f))
    return out


def rate_cell(ds: list[dict], key: str = "sr_075", trials: int = 100) -> str:
    """One table cell of a success rate over trial seeds: mean +- std over the evaluations ``ds`` (one per trial seed,
    ``trials`` each), and in brackets the 95 % interval of all their trials together (normal approximation)."""
    v = [d[key] for d in ds]
    p = st.mean(v)
    half = 1.96 * math.sqrt(p * (1 - p) / (trials * len(v)))
    return f"{p:.2f} +- {st.pstdev(v):.2f} [{max(p - half, 0):.2f}, {min(p + half, 1):.2f}]"


def mean(ds: list[dict]) -> dict[str, float]:
    return {k: st.mean(d[k] for d in ds) for k in KEYS}


def print_batch(folder: Path, start: dict[int, float], samples: int = 4096 * 24) -> None:
    """Print the batch's tables. ``start``: env-steps on legs of each training seed's starting checkpoint;
    ``samples``: env-steps per iteration (environments x steps per rollout)."""
    picks = json.loads((folder / "picks.json").read_text())
    print("| run | start (env-steps on legs) | pick: iteration (env-steps on legs) | selection set | SR<0.65 | SR<0.75 | OGD [m] | "
          "falls (leader / follower) | robot collisions | SR<0.75 per seed 100 / 101 / 102 | final: iteration (env-steps) | final, SR<0.75 (per seed) | final, falls |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    groups: dict[tuple[str, str], list[dict]] = {}
    for run, p in sorted(picks.items()):
        arm, seed = run.rsplit("_seed", 1)
        seed = int(seed)
        log = last_json(folder / "r" / f"train_{run}.log")
        pk, fn = load_report(folder, f"pick_{run}_it{p['iteration']}"), load_report(folder, f"final_{run}")
        if pk is None:
            continue
        m = mean(pk)
        groups.setdefault(("pick", arm), []).append(m)
        ftxt, ffall = "-", "-"
        if fn is not None:
            fm = mean(fn)
            groups.setdefault(("final", arm), []).append(fm)
            ftxt = f"{fm['sr_075']:.2f} ({' / '.join(format(d['sr_075'], '.2f') for d in fn)})"
            ffall = f"{fm['fallen']:.2f}"
        print(f"| {run} | {start[seed] / 1e6:.1f} M | {p['iteration']} ({(start[seed] + p['iteration'] * samples) / 1e6:.1f} M) | "
              f"{p['sr_075']:.2f} | {m['sr_065']:.2f} | {m['sr_075']:.2f} | {m['ogd_mean']:.2f} | {m['fallen']:.2f} "
              f"({m['fallen_leader']:.2f} / {m['fallen_follower']:.2f}) | {m['robots_collided']:.2f} | "
              f"{' / '.join(format(d['sr_075'], '.2f') for d in pk)} | {log['iteration']} ({(start[seed] + log['env_steps']) / 1e6:.1f} M) | "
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
        rows = [json.loads(line) for line in (folder / "runs" / run / "scalars.jsonl").read_text().splitlines()]
        a, b = rows[0], rows[-1]
        print(f"{run}: std leader {a['policy/std_leader']:.2f} -> {b['policy/std_leader']:.2f}, follower {a['policy/std_follower']:.2f} -> "
              f"{b['policy/std_follower']:.2f}; L_CE {a['loss/cross_entropy']:.2f} -> {b['loss/cross_entropy']:.2f} nats; r_obj per step "
              f"{a['step/r_obj']:.2f} -> {b['step/r_obj']:.2f}; approx-KL median leader "
              f"{st.median(r['policy/approx_kl_leader'] for r in rows):.4f}, follower {st.median(r['policy/approx_kl_follower'] for r in rows):.4f}")
