"""Deployment export of each actor: TorchScript always, ONNX where the ``onnx`` package is installed.

An exported actor maps one robot's observation [B, D] to its mean command [B, 3] (vx, vy [m/s],
wz [rad/s]; clipped, or clipped and scaled as its checkpoint was trained: ``rl.policy.to_commands``);
its input normaliser is frozen inside. The CoLF follower's auxiliary leader-action head is dropped:
deployment never uses it.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import warnings
from pathlib import Path

import torch
from torch import nn

from rl.networks import GaussianActor
from rl.policy import LearnedPolicy, clip_to_bound, command_bounds


class DeterministicActor(nn.Module):
    """obs [B, D] -> command [B, 3]: ``clip_to_bound(mean action, bound) * scale``, the map of
    :func:`rl.policy.to_commands` (bound and scale from :func:`rl.policy.command_bounds`)."""

    def __init__(self, actor: GaussianActor, action_limit: torch.Tensor, command_scale: torch.Tensor | None = None):
        super().__init__()
        self.normalizer = copy.deepcopy(actor.normalizer).cpu()
        self.net = copy.deepcopy(actor.net).cpu()
        self.action_dim = actor.action_dim
        bound, scale = command_bounds(action_limit, command_scale)
        self.register_buffer("bound", bound.detach().clone().float().cpu())
        self.register_buffer("scale", scale.detach().clone().float().cpu())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        mean = self.net(self.normalizer(obs))[:, : self.action_dim]
        return clip_to_bound(mean, self.bound) * self.scale


def deterministic_actors(policy: LearnedPolicy) -> dict[str, DeterministicActor]:
    return {robot: DeterministicActor(actor, policy.action_limit, policy.command_scale).eval()
            for robot, actor in zip(("leader", "follower"), policy.model.actors)}


def onnx_available() -> bool:
    return importlib.util.find_spec("onnx") is not None


def export_policy(checkpoint: str | Path, out_dir: str | Path, onnx: bool | None = None) -> dict[str, str]:
    """Write <out_dir>/<robot>.pt (TorchScript), <robot>.onnx if ONNX export runs, and export.json.

    ``onnx``: None exports ONNX when the package is installed; True requires it (error if missing).
    Returns {file kind: path}.
    """
    if onnx and not onnx_available():
        raise RuntimeError("ONNX export asked for, but the 'onnx' package is not installed (pip install onnx)")
    do_onnx = onnx_available() if onnx is None else onnx
    policy = LearnedPolicy(checkpoint, device="cpu")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written: dict[str, str] = {}
    meta = {"checkpoint": policy.checkpoint_path, "method": policy.cfg.method, "actors": {}}
    for robot, module in deterministic_actors(policy).items():
        obs_dim = policy.model.leader.obs_dim if robot == "leader" else policy.model.follower.obs_dim
        with warnings.catch_warnings():
            # TorchScript is deprecated upstream but is still what C++ deployments (libtorch) load.
            warnings.simplefilter("ignore", DeprecationWarning)
            scripted = torch.jit.script(module)
        path = out_dir / f"{robot}.pt"
        scripted.save(str(path))
        written[f"{robot}_torchscript"] = str(path)
        if do_onnx:
            onnx_path = out_dir / f"{robot}.onnx"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                torch.onnx.export(module, (torch.zeros(1, obs_dim),), str(onnx_path), dynamo=False,
                                  input_names=["obs"], output_names=["action"],
                                  dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}})
            written[f"{robot}_onnx"] = str(onnx_path)
        meta["actors"][robot] = {"observation": policy.sources[robot], "obs_dim": obs_dim,
                                 "action": "vx, vy [m/s], wz [rad/s] in the robot's base frame",
                                 "action_limit": policy.action_limit.tolist(),
                                 "command_scale": None if policy.command_scale is None else policy.command_scale.tolist()}
    (out_dir / "export.json").write_text(json.dumps(meta, indent=2) + "\n")
    written["meta"] = str(out_dir / "export.json")
    return written
