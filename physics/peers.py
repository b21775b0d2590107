"""Peer simulators timed the same way as ours (``colf-mb bench env --peer vmas``).

VMAS's ``transport`` scenario (2-D point-mass agents pushing a package; each step is 0.1 s of
simulated time) with random continuous actions, stepped on the same device at the same number of
environments. Needs the optional ``vmas`` package (``pip install -e .[peers]``).
"""

from __future__ import annotations

import time
from datetime import datetime, timezone

import torch

from physics.bench import _sync, device_name

VMAS_STEP_S = 0.1
"""Simulated seconds per VMAS step (its default dt)."""


def bench_vmas_transport(num_envs: int, steps: int, device: str = "cpu", warmup: int = 10, seed: int = 0) -> dict:
    try:
        import vmas
    except ImportError as err:  # an explicit error: the comparison cannot run without the peer
        raise RuntimeError("the VMAS peer benchmark needs the vmas package: pip install -e '.[peers]'") from err
    env = vmas.make_env("transport", num_envs=num_envs, device=device, continuous_actions=True, n_agents=2, seed=seed)
    env.reset()
    gen = torch.Generator(device=device).manual_seed(seed)
    actions = [[torch.rand(num_envs, 2, generator=gen, device=device) * 2 - 1 for _ in env.agents] for _ in range(8)]
    for i in range(warmup):
        env.step(actions[i % 8])
    _sync(device)
    start = time.perf_counter()
    for i in range(steps):
        env.step(actions[i % 8])
    _sync(device)
    rate = num_envs * steps / (time.perf_counter() - start)
    return {
        "env_steps_per_s": rate,
        "sim_seconds_per_s": rate * VMAS_STEP_S,
        "num_envs": num_envs,
        "steps": steps,
        "device": device,
        "device_name": device_name(device),
        "mode": "vmas_transport_2d",
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d"),
    }
