"""Which of the legged robots' differences breaks a policy trained on base? The shipped base colf on the base robot
model with one legged-like change at a time (and the trot's command shaping): the load observer off (a push slows
the robot, as on legs), a lower foot traction (mu_feet), a slower velocity response (tau). One goal, free contact,
TRIALS trials from SEED. Usage: python3 base_ablation.py OUT.jsonl [TRIALS] [SEED] [CASE ...]."""
import dataclasses
import json
import sys
import time

import torch

from colf_mb.evaluation import evaluate
from physics import env as env_module
from physics.robots import BaseRobot, BaseRobotParams
from rl.policy import LearnedPolicy

CASES = {
    "plain": {},
    "observer_off": {"observer_tau": 1.0e9},            # the load estimate stays ~0: no push compensation
    "mu_feet_0.4": {"mu_feet": 0.4},                    # traction 47 N (0.8: 94 N)
    "mu_feet_0.25": {"mu_feet": 0.25},                  # traction 29 N
    "observer_off_mu_0.4": {"observer_tau": 1.0e9, "mu_feet": 0.4},
    "tau_0.3": {"tau": 0.3},                            # slower first-order response (0.1 s)
}


def main():
    out, trials, seed = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 50, int(sys.argv[3]) if len(sys.argv) > 3 else 100
    names = sys.argv[4:] or list(CASES)
    torch.set_num_threads(1)
    original = env_module.ROBOT_MODELS["base"]
    for name in names:
        for shaping in ("none", "trot"):
            params = dataclasses.replace(BaseRobotParams(), **CASES[name])
            env_module.ROBOT_MODELS["base"] = lambda p=params, **kw: BaseRobot(params=p, **kw)
            t0 = time.time()
            r = evaluate(LearnedPolicy("colf"), scenario="one_goal", trials=trials, contact="free", seed=seed, robot="base",
                         command_shaping=shaping)
            row = {"case": name, "params": CASES[name], "command_shaping": shaping, "trials": trials, "seed": seed,
                   **{k: r[k] for k in ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided")}, "wall_s": round(time.time() - t0, 1)}
            print(json.dumps(row), flush=True)
            with open(out, "a") as f:
                f.write(json.dumps(row) + "\n")
    env_module.ROBOT_MODELS["base"] = original


if __name__ == "__main__":
    main()
