"""Issue 19's GPU measurements in one process, within a wall-clock budget (``python3 -m
studies.gpu_paper_perception OUT --budget-s 430``):

1. cost of each camera (``fast``, ``paper``): perception-based env-steps/s at 16 and 128
   environments (``bench perception``: scripted pusher, perceiving every step, 100 steps);
2. single-frame grounding error of each camera at 1, 3 and 5 m, object and goal, one_goal
   (``bench perception-error``, 64 environments);
3. the ``paper`` table's perceiving executions (``perception``, ``leader_oracle``) on the shipped
   checkpoints, 3 trial seeds x 100 trials batched per (method, scenario, execution), fast camera,
   CoLF and MAPPO (AAC) first;
4. the same with the paper camera for CoLF and MAPPO (AAC), ``perception`` (then ``leader_oracle``).

Every result is appended to a JSON-lines file in OUT as it finishes (``log.txt``, ``cost.jsonl``,
``error.jsonl``, ``paper_rows.jsonl``, ``paper_seeds.jsonl``, ``hardware.json``); a unit whose
predicted time (from the units before it) would pass the budget is skipped and logged as such.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

T0 = time.perf_counter()


def main() -> None:
    import torch

    from colf_mb.jsonout import dumps

    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--budget-s", type=float, default=430.0)
    parser.add_argument("--device", default="cuda:0")
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, for a CPU check of the script itself")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    deadline = T0 + args.budget_s
    device = args.device
    torch.set_num_threads(4)

    def log(msg: str) -> None:
        line = f"[{time.perf_counter() - T0:7.1f} s] {msg}"
        print(line, flush=True)
        with open(out / "log.txt", "a") as f:
            f.write(line + "\n")

    def append(name: str, row: dict) -> None:
        with open(out / name, "a") as f:
            f.write(dumps(row) + "\n")

    from physics.hardware import device_name, versions

    (out / "hardware.json").write_text(json.dumps({"device": device, "device_name": device_name(device), "versions": versions(),
                                                   "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, indent=2))
    log(f"device {device_name(device)}")

    from colf_mb.perception.benchmarks import perception_throughput, range_error
    from colf_mb.perception.camera import camera_spec
    from colf_mb.perception.grounding import make_grounder
    from studies import paper

    sizes, steps, distances, views, trials = ((2,), 4, (3.0,), 2, 2) if args.smoke else ((16, 128), 100, (1.0, 3.0, 5.0), 64, None)
    # 1. cost (the first call compiles the kernels: a warm-up at 16 envs first)
    perception_throughput(sizes[0], 10, device=device)
    log("warm-up done")
    rate = {}
    for camera in ("fast", "paper"):
        for n in sizes:
            t = time.perf_counter()
            r = perception_throughput(n, steps, device=device, camera=camera)
            rate[camera] = r["perception_env_steps_per_s"]
            append("cost.jsonl", r)
            log(f"cost {camera} {n} envs: {r['perception_env_steps_per_s']:.0f} env-steps/s (oracle {r['oracle_env_steps_per_s']:.0f}), {time.perf_counter() - t:.1f} s")
    # 2. grounding error
    grounder = make_grounder("builtin", device)
    for camera in ("fast", "paper"):
        for distance in distances:
            for target in ("object", "goal"):
                r = range_error(distance, views, target, "one_goal", 0, grounder=grounder, spec=camera_spec(camera), device=device)
                append("error.jsonl", r)
                log(f"error {camera} {target} {distance} m: median {r['median_error_m']:.3f} m, detected {r['detection_rate']:.2f}")
    # 3-4. the paper table's perceiving executions
    base = dict(paper.FULL) | {"checkpoints": "shipped"}
    if trials:
        base |= {"trials": trials, "episode_length_s": 0.5}
    slower = rate["fast"] / rate["paper"]  # paper camera against fast, perceiving every step (an upper bound at every 5)
    log(f"paper camera {slower:.1f}x slower than fast at {sizes[-1]} envs")
    first, rest = ("colf", "mappo_aac"), ("mappo", "colf_no_ce", "colf_no_aac")
    units = [(m, s, e, "fast", base["seeds"]) for m in first for e in ("perception", "leader_oracle") for s in ("one_goal", "two_goal")]
    units += [(m, s, "perception", "paper", [0]) for m in first for s in ("one_goal", "two_goal")]
    units += [(m, s, e, "fast", base["seeds"]) for m in rest for e in ("perception", "leader_oracle") for s in ("one_goal", "two_goal")]
    units += [(m, s, "leader_oracle", "paper", [0]) for m in first for s in ("one_goal", "two_goal")]
    per_trial_s: dict[str, float] = {}
    for method, scenario, execution, camera, seeds in units:
        trials = base["trials"] * len(seeds)
        guess = per_trial_s.get(camera, per_trial_s.get("fast", 0.0) * (slower if camera == "paper" else 1.0)) * trials
        left = deadline - time.perf_counter()
        if guess > left:
            log(f"skipped {method} {scenario} {execution} {camera}: predicted {guess:.0f} s, {left:.0f} s left")
            continue
        t = time.perf_counter()
        cfg = base | {"camera": camera}
        row, seed_rows = paper.evaluate_method(method, seeds, Path("no_runs"), cfg, device, execution, scenario)
        wall = time.perf_counter() - t
        per_trial_s[camera] = max(per_trial_s.get(camera, 0.0), wall / trials)
        append("paper_rows.jsonl", row | {"camera": camera, "wall_s": wall})
        for r in seed_rows:
            append("paper_seeds.jsonl", r | {"wall_s": wall})
        log(f"paper {method} {scenario} {execution} {camera} x{trials}: SR<0.75 {row['sr_075_mean']:.2f} (any {row['sr_any_075_mean']:.2f}), "
            f"OGD {row['ogd_mean_mean']:.2f} m, {wall:.1f} s")
    log("done")


if __name__ == "__main__":
    main()
