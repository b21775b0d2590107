"""``misalignment``: two-goal ambiguity and viewpoint differences under onboard perception.

On ``two_goal`` ("Green cylinder" fits both landmarks) every robot grounds the text in its own
camera images. Per trial the two robots' world-frame goal estimates are compared at every
perception step where both have one; a trial *disagrees* when their distance exceeds 1 m at the
first step where both robots have an estimate (the moment the policies commit). Reported per
method: the disagreement rate, the mean first-estimate distance, and the success rate
(delta < 0.65 m, nearer landmark) conditioned on agreement and on disagreement.
"""

from __future__ import annotations

import torch

from studies.common import ResultsFolder, checked_subset

METHODS = ("colf", "colf_no_ce", "mappo_aac", "mappo")
DISAGREE_M = 1.0
FULL = {"trials": 100, "every": 5, "episode_length_s": 20.0}
QUICK = {"trials": 4, "every": 10, "episode_length_s": 6.0}


class GoalDisagreementRecorder:
    """Wraps a perceiving controller; records the two robots' goal estimates' distance [m] at the
    first step where both have one (NaN until then), per environment."""

    def __init__(self, perceiving):
        self.inner = perceiving
        self.name = perceiving.name
        self.first_distance = None

    def reset(self, env, env_ids=None):
        self.inner.reset(env, env_ids)
        self.first_distance = torch.full((env.num_envs,), float("nan"), device=env.device)

    def act(self, env, obs):
        actions = self.inner.act(env, obs)
        goal = self.inner.perception.trackers["goal"]
        both = goal.seen.all(-1) & torch.isnan(self.first_distance) & (env.episode_step > 0)
        distance = (goal.world_xy[:, 0] - goal.world_xy[:, 1]).norm(dim=-1)
        self.first_distance = torch.where(both, distance, self.first_distance)
        return actions


def evaluate_method(method: str, cfg: dict, device: str) -> dict:
    from colf_mb.evaluation import rollout
    from colf_mb.perception.pipeline import PerceptionConfig
    from colf_mb.perception.wrapper import PerceivingController
    from colf_mb.registry import make_controller
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=cfg["trials"], device=device, scenario="two_goal", seed=0, episode_length_s=cfg["episode_length_s"]))
    env.reset()
    recorder = GoalDisagreementRecorder(PerceivingController(make_controller(method, device), PerceptionConfig(grounder="builtin", every=cfg["every"])))
    result = rollout(env, recorder)
    d = recorder.first_distance.cpu()
    success = (result.final_distance.cpu() < 0.65)
    known = ~torch.isnan(d)
    disagree = known & (d > DISAGREE_M)
    agree = known & ~disagree

    def rate(mask):
        return float(success[mask].float().mean()) if mask.any() else float("nan")

    return {
        "method": method,
        "trials": int(d.numel()),
        "both_estimated": float(known.float().mean()),
        "disagreement_rate": float(disagree.float().sum() / known.float().sum().clamp_min(1)),
        "first_estimate_distance_mean_m": float(d[known].mean()) if known.any() else float("nan"),
        "sr_065": float(success.float().mean()),
        "sr_065_if_agree": rate(agree),
        "sr_065_if_disagree": rate(disagree),
    }


def run(out: str, quick: bool = False, device: str = "cpu", methods: tuple[str, ...] = METHODS) -> str:
    """``methods`` (``--methods``): a subset of ``METHODS``. Full protocol: 4 methods x 100
    perceiving two-goal episodes of 20 s, about 3.5 min on an H200."""
    methods = checked_subset("methods", methods, METHODS)
    cfg = dict(QUICK if quick else FULL)
    folder = ResultsFolder.create(out, "misalignment", {"quick": quick, "methods": methods, "disagree_m": DISAGREE_M, **cfg}, device)
    rows = [evaluate_method(m, cfg, device) for m in methods]
    folder.write_rows("misalignment", rows)
    plot(rows, folder.path / "misalignment.png")
    parts = [f"{r['method']}: disagree {r['disagreement_rate']:.2f}, SR {r['sr_065']:.2f}" for r in rows]
    return folder.write_summary("misalignment: " + "; ".join(parts))


def plot(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.bar(x - 0.25, [r["disagreement_rate"] for r in rows], 0.25, label="goal estimates disagree (> 1 m)")
    ax.bar(x, [r["sr_065_if_agree"] for r in rows], 0.25, label="SR | agree")
    ax.bar(x + 0.25, [r["sr_065_if_disagree"] for r in rows], 0.25, label="SR | disagree")
    ax.set_xticks(x, [r["method"] for r in rows])
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
