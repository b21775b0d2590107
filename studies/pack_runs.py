"""Evaluate trained runs with ground-truth positions and pack them for shipping.

For each run folder in RUNS: evaluate its latest checkpoint on ``one_goal`` and ``two_goal``, on the
robot model and locomotion it trained under (``--trials`` episodes each; 0 skips the evaluation, to run it elsewhere) and write ``eval.json``;
then write ``trained_<method>.tgz`` with, per run, a weights-only checkpoint (``<run>.pt``: no
optimiser or RNG state), ``config.json``, ``scalars.jsonl`` (learning curves) and the evaluation.
"""

from __future__ import annotations

import argparse
import json
import tarfile
import tempfile
from pathlib import Path

import torch


def weights_only(checkpoint: Path, dest: Path) -> None:
    payload = torch.load(checkpoint, map_location="cpu", weights_only=False)
    for key in ("optimizer", "rng"):
        payload.pop(key, None)
    torch.save(payload, dest)


def run_env(run: Path) -> dict:
    """The robot model, locomotion controller and base drive a run trained under (``config.json``'s
    ``env.robot``, ``env.locomotion``, ``env.command_shaping`` and ``env.base_load_compensation``; runs from
    before one existed: base, trot, none, True), as ``EnvConfig`` keywords, so that a run is evaluated under
    what it trained on."""
    env = json.loads((run / "config.json").read_text()).get("env", {})
    return {"robot": env.get("robot", "base"), "locomotion": env.get("locomotion", "trot"),
            "command_shaping": env.get("command_shaping", "none"),
            "base_load_compensation": env.get("base_load_compensation", True)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("runs")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--out", default=".")
    args = parser.parse_args()

    from colf_mb.evaluation import evaluate
    from rl import checkpoint as ckpt
    from rl.policy import LearnedPolicy

    runs = sorted(p for p in Path(args.runs).iterdir() if (p / "checkpoints").is_dir())
    results = {}
    for run in runs:
        results[run.name] = {
            "env_steps": torch.load(ckpt.latest_checkpoint(run), map_location="cpu", weights_only=False)["env_steps"]}
        if args.trials == 0:
            print(run.name, "env_steps", results[run.name]["env_steps"], flush=True)
            continue
        policy = LearnedPolicy(run, device=args.device)
        env = run_env(run)  # a policy trained on legs is evaluated on legs, under its locomotion
        results[run.name].update(env)
        for scenario in ("one_goal", "two_goal"):
            results[run.name][scenario] = dict(evaluate(policy, scenario=scenario, trials=args.trials, device=args.device, **env))
        print(run.name, json.dumps({s: {k: results[run.name][s][k] for k in ("sr_065", "sr_075", "ogd_mean")} for s in ("one_goal", "two_goal")}), flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "eval.json").write_text(json.dumps(results, indent=2))
    methods = sorted({json.loads((run / "config.json").read_text())["method"] for run in runs})
    with tempfile.TemporaryDirectory() as tmp:
        for method in methods:  # one archive per method keeps each file small enough to ship back
            with tarfile.open(out / f"trained_{method}.tgz", "w:gz") as tar:
                for run in runs:
                    if json.loads((run / "config.json").read_text())["method"] != method:
                        continue
                    dest = Path(tmp) / f"{run.name}.pt"
                    weights_only(ckpt.latest_checkpoint(run), dest)
                    tar.add(dest, arcname=f"{run.name}/{run.name}.pt")
                    for name in ("config.json", "scalars.jsonl"):
                        if (run / name).exists():
                            tar.add(run / name, arcname=f"{run.name}/{name}")

if __name__ == "__main__":
    main()
