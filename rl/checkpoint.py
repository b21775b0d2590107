"""Checkpoint files: atomic writes, lookup of a run's latest checkpoint, model reconstruction."""

from __future__ import annotations

import os
import re
from pathlib import Path

import torch

from rl.config import TrainConfig
from rl.methods import get_method, resolve_ce_coef
from rl.networks import ActorCritic

FORMAT_VERSION = 1
_NAME = re.compile(r"model_(\d+)\.pt$")


def checkpoint_name(iteration: int) -> str:
    return f"model_{iteration:06d}.pt"


def save_atomic(payload: dict, path: str | Path) -> Path:
    """torch.save to a temporary file in the same folder, fsync, then rename over ``path``.

    A reader never sees a half-written checkpoint, even if training is killed mid-write.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as handle:
        torch.save(payload, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    return path


def latest_checkpoint(path: str | Path) -> Path:
    """``path`` itself if it is a file; else the highest-iteration checkpoint of a run folder."""
    path = Path(path)
    if path.is_file():
        return path
    folder = path / "checkpoints" if (path / "checkpoints").is_dir() else path
    found = sorted((int(m.group(1)), p) for p in folder.glob("model_*.pt") if (m := _NAME.search(p.name)))
    if not found:
        raise FileNotFoundError(f"no checkpoint model_<iteration>.pt in {folder}")
    return found[-1][1]


def load(path: str | Path, device: str | torch.device = "cpu") -> dict:
    path = latest_checkpoint(path)
    payload = torch.load(path, map_location=device, weights_only=False)
    if payload.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: checkpoint format {payload.get('format_version')!r}, "
                         f"this code reads {FORMAT_VERSION}")
    payload["path"] = str(path)
    return payload


def build_model(cfg: TrainConfig, input_dims: dict[str, int]) -> ActorCritic:
    """The ActorCritic of a method, with input widths {leader, follower, critic}."""
    spec = get_method(cfg.method)
    ce_coef = resolve_ce_coef(spec, cfg.ce_coef)
    return ActorCritic(input_dims["leader"], input_dims["follower"], input_dims["critic"], tuple(cfg.hidden_dims),
                       cfg.init_std, follower_predicts_leader=ce_coef > 0, value_norm_beta=cfg.value_norm_beta,
                       normalize_observations=cfg.obs_norm)


def model_from_checkpoint(payload: dict, device: str | torch.device = "cpu") -> tuple[ActorCritic, TrainConfig]:
    cfg = TrainConfig.from_dict(payload["config"])
    model = build_model(cfg, payload["input_dims"]).to(device)
    model.load_state_dict(payload["model"])
    model.eval()
    return model, cfg
