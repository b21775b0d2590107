"""Small helpers shared by the tests (placing bodies, stepping with constant commands)."""

from __future__ import annotations

import torch

from physics import EnvConfig, TransportEnv

FAR = 6.0  # [m] robots parked this far from the box do not interact with it


def make_env(**kw) -> TransportEnv:
    kw.setdefault("num_envs", 1)
    kw.setdefault("scenario", "train")
    return TransportEnv(EnvConfig(**kw))


def place(env: TransportEnv, obj, robots, goal=None):
    """Place every env identically: obj (x, y, yaw), robots [[x, y, yaw], [x, y, yaw]]."""
    n = env.num_envs
    g = env.scenario.num_landmarks
    goal = goal if goal is not None else [[5.0, 5.0]] * g
    return env.reset_to(
        torch.tensor(obj, dtype=torch.float32).expand(n, 3),
        torch.tensor(robots, dtype=torch.float32).expand(n, 2, 3),
        torch.tensor(goal, dtype=torch.float32).expand(n, g, 2),
    )


def run(env: TransportEnv, command, steps: int):
    """Step with a constant command [2, 3] (or [N, 2, 3]); return the box pose history [steps, N, 3]."""
    a = torch.as_tensor(command, dtype=torch.float32).expand(env.num_envs, 2, 3)
    poses = []
    for _ in range(steps):
        env.step(a)
        poses.append(env.object_pose.clone())
    return torch.stack(poses)


# Outcome columns of the rigid_vs_free rows that are continuous in the trajectory [m], and the
# success-rate columns, which are thresholds of the same final distances.
ROW_DISTANCES = ("ogd_mean", "ogd_lo", "ogd_hi")
ROW_RATES = ("sr_065", "sr_065_lo", "sr_065_hi", "terminated")


def assert_rows_close(rows, expected, distance_atol: float = 0.02, losses_atol: float = 0.5) -> None:
    """Two lists of study rows describe the same outcomes, up to floating-point rounding.

    Two layouts of one computation (batch sizes, processes, thread counts) need not round alike:
    each world's contact forces are summed in an order that depends on the layout, and a contact
    rollout amplifies a last-bit difference (measured 2026-12-17 on an AMD EPYC: identical until the
    first robot-box contact, 5 mm apart 0.6 s later). So the identity columns must match exactly, the
    final distances within ``distance_atol`` (a condition's own effect is ten times that in the
    tests that use this), and the contact-loss counts within ``losses_atol`` per trial. Success
    rates are thresholds of those distances; they are compared exactly, which holds wherever no
    distance is within ``distance_atol`` of a threshold (the tests' cells are far from 0.65 m).
    Rows may be dicts of numbers or of CSV strings.
    """
    assert len(rows) == len(expected)
    for got, want in zip(rows, expected):
        assert set(got) == set(want)
        numeric = set(ROW_DISTANCES + ROW_RATES + ("contact_losses_mean",))
        for key in set(got) - numeric:
            assert str(got[key]) == str(want[key]), key
        for key in ROW_DISTANCES:
            assert abs(float(got[key]) - float(want[key])) <= distance_atol, (key, got[key], want[key])
        for key in ROW_RATES:
            assert float(got[key]) == float(want[key]), (key, got[key], want[key])
        assert abs(float(got["contact_losses_mean"]) - float(want["contact_losses_mean"])) <= losses_atol


class ObservationRecorder:
    """A controller that commands (0.1 m/s, 0.1 m/s, 0.1 rad/s) and keeps the observations it was given."""

    name = "recorder"

    def __init__(self):
        self.seen = []

    def reset(self, env, env_ids=None):
        pass

    def act(self, env, obs):
        self.seen.append({k: v.clone() for k, v in obs.items()})
        return torch.full((env.num_envs, 2, 3), 0.1)
