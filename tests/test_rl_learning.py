"""A short seeded CoLF run on an easy setting raises the object-goal reward r_obj (real environment).

Easy setting: the leader starts 2.5 cm behind a light box (4 kg, friction 0.3), facing the goal
1.5 m straight ahead; the follower beside it. Pushing straight on is enough, so about 170k
env-steps (under a minute on one core) lift r_obj well above its start value 6*exp(-1.5) = 1.34.
The curve is read back from the run's TensorBoard file, which also checks the logging.
"""

import math

import pytest
import torch

physics = pytest.importorskip("physics")
from physics import scenarios  # noqa: E402
from physics.scenarios import Scenario, uniform  # noqa: E402

from rl.config import TrainConfig  # noqa: E402
from rl.runner import Runner  # noqa: E402

START_R_OBJ = 6.0 * math.exp(-1.5)


def _push_ahead(n, gen, device):
    heading = uniform(-math.pi, math.pi, (n,), gen, device)
    ahead = torch.stack([heading.cos(), heading.sin()], -1)
    left = torch.stack([-ahead[:, 1], ahead[:, 0]], -1)
    box = torch.zeros(n, 2, device=device)
    yaw = heading[:, None]
    leader = torch.cat([box - 0.62 * ahead, yaw], -1)  # body half-length 0.3 + box half-width 0.295
    follower = torch.cat([box - 0.62 * ahead + 1.0 * left, yaw], -1)
    return torch.cat([box, yaw], -1), torch.stack([leader, follower], 1), (box + 1.5 * ahead)[:, None]


def _scalars(run_dir, tag):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir))
    events.Reload()
    return [event.value for event in events.Scalars(tag)]


def test_short_colf_run_raises_r_obj(tmp_path, monkeypatch):
    # A test-only scenario, removed again after the test (the registry has no public removal).
    monkeypatch.setitem(scenarios._REGISTRY, "rl_test_push_ahead",
                        Scenario("rl_test_push_ahead", 1, False, _push_ahead, "leader behind the box, goal ahead"))
    cfg = TrainConfig.from_flat(method="colf", scenario="rl_test_push_ahead", num_envs=128, total_steps=170_000, seed=0,
                      episode_length_s=3.0, box_mass=4.0, box_friction=0.3, torch_threads=1, progress=False,
                      out=str(tmp_path), run_name="learn", save_interval=1000)
    runner = Runner(cfg)
    runner.learn()
    r_obj = _scalars(runner.run_dir, "step/r_obj")
    assert len(r_obj) == runner.iteration == math.ceil(170_000 / (128 * 24))
    assert r_obj[0] == pytest.approx(START_R_OBJ, abs=0.05)
    final = sum(r_obj[-5:]) / 5
    assert final > r_obj[0] + 0.8, f"r_obj did not rise: first {r_obj[0]:.3f}, last five {r_obj[-5:]}"
