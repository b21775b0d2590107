"""Checkpoint files: atomic writes, lookup of a run's latest checkpoint, model reconstruction.

Every way a checkpoint can be unusable (missing, empty, truncated, not a checkpoint, weights that
do not fit its own config) raises :class:`CheckpointError` (a ``ValueError``) with one line naming
the file and what is wrong.
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import torch

from physics.config import check_device
from rl.config import TrainConfig
from rl.methods import get_method, resolve_ce_coef
from rl.networks import ActorCritic

FORMAT_VERSION = 1
_NAME = re.compile(r"model_(\d+)\.pt$")
_TEMPORARY = re.compile(r"^\..+\.tmp-(\d+)$")
_KEYS = ("format_version", "config", "input_dims", "model", "sources", "action_limit")


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used; the message names the file and the problem."""


class CheckpointNotFoundError(CheckpointError, FileNotFoundError):
    """No checkpoint where one was expected (a ``FileNotFoundError`` too)."""


class CheckpointFallbackWarning(UserWarning):
    """:func:`load` skipped a run's unreadable latest checkpoint(s) for an earlier good one."""


def checkpoint_name(iteration: int) -> str:
    return f"model_{iteration:06d}.pt"


def save_atomic(payload: dict, path: str | Path) -> Path:
    """torch.save to a temporary file in the same folder, fsync, then rename over ``path``.

    A reader never sees a half-written checkpoint, even if training is killed mid-write.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as handle:
            torch.save(payload, handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a failed or interrupted write leaves no temporary behind
        raise
    return path


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Delete the ``.<name>.tmp-<pid>`` files of :func:`save_atomic` in ``folder`` whose writer is
    gone (a killed run's; this process writes none while it calls this). Returns what it deleted."""
    folder = Path(folder)
    removed = []
    for tmp in folder.glob(".*.tmp-*") if folder.is_dir() else ():
        match = _TEMPORARY.match(tmp.name)
        if match and tmp.is_file() and (int(match.group(1)) == os.getpid() or not _alive(int(match.group(1)))):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def numbered_checkpoints(folder: str | Path) -> list[tuple[int, Path]]:
    """(iteration, path) of a folder's model_<iteration>.pt files, oldest first (no final.pt)."""
    return sorted((int(m.group(1)), p) for p in Path(folder).glob("model_*.pt") if (m := _NAME.search(p.name)))


def _checkpoints(folder: Path) -> list[Path]:
    """A folder's model_<iteration>.pt files, newest first."""
    return [p for _, p in reversed(numbered_checkpoints(folder))]


def latest_checkpoint(path: str | Path) -> Path:
    """``path`` itself if it is a file; else the highest-iteration checkpoint of a run folder."""
    return _candidates(path)[0]


def _candidates(path: str | Path) -> list[Path]:
    """``[path]`` for a file; else a run folder's (or checkpoints folder's) checkpoints, newest first."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.exists():
        raise CheckpointNotFoundError(f"checkpoint must be a checkpoint file or run folder, got {str(path)!r}, which does "
                                      f"not exist; check the path")
    folder = path / "checkpoints" if (path / "checkpoints").is_dir() else path
    found = _checkpoints(folder)
    if not found:
        raise CheckpointNotFoundError(f"checkpoint folder must hold a model_<iteration>.pt, got none in {folder}; "
                                      f"pass a run folder of colf-mb train or a checkpoint file")
    return found


def _first_line(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    text = lines[0] if lines else ""
    return f"{type(error).__name__}: {text[:160]}" if text else type(error).__name__


def read(path: str | Path, device: str | torch.device = "cpu") -> dict:
    """One checkpoint file's payload (``payload["path"]``: the file), or :class:`CheckpointError`."""
    path = Path(path)
    size = path.stat().st_size
    if size == 0:
        raise CheckpointError(f"checkpoint {path} must hold a saved run, got an empty file (0 bytes: its write never "
                              f"finished); use an earlier checkpoint of the run")
    try:
        payload = torch.load(path, map_location=device, weights_only=False)
    except Exception as error:  # truncated zip, random bytes, a pickle of something else, ...
        raise CheckpointError(f"checkpoint {path} must be a file written by torch.save, got {size} unreadable bytes "
                              f"(truncated or not a checkpoint: {_first_line(error)}); use another checkpoint of the "
                              f"run") from None
    missing = [k for k in _KEYS if k not in payload] if isinstance(payload, dict) else list(_KEYS)
    if not missing and not isinstance(payload["config"], dict):
        missing = ["a config dict"]
    if missing:
        raise CheckpointError(f"checkpoint {path} must be a colf-mb training checkpoint, got a "
                              f"{type(payload).__name__} without {', '.join(missing)}; use a checkpoint written by "
                              f"colf-mb train")
    if payload.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path} must have format version {FORMAT_VERSION}, got "
                              f"{payload.get('format_version')!r}; use a checkpoint written by this version")
    if payload.get("method", payload["config"].get("method")) != payload["config"].get("method"):
        raise CheckpointError(f"checkpoint {path} must name one method, got method {payload['method']!r} with a "
                              f"{payload['config'].get('method')!r} config; use an unmodified checkpoint")
    payload["path"] = str(path)
    return payload


def load(path: str | Path, device: str | torch.device = "cpu", fallback: bool = False) -> dict:
    """The payload of checkpoint file ``path``, or of a run folder's latest checkpoint.

    ``fallback`` (run folders only): when the latest checkpoint is unreadable, use the newest
    readable one, announcing each skipped file with a :class:`CheckpointFallbackWarning`; a
    :class:`CheckpointError` lists every file when none is readable.
    """
    if isinstance(device, str):
        check_device(device)
    candidates = _candidates(path)
    if not fallback or len(candidates) == 1 and Path(path).is_file():
        return read(candidates[0], device)
    problems = []
    for candidate in candidates:
        try:
            payload = read(candidate, device)
        except CheckpointError as error:
            problems.append(str(error))
            continue
        for problem in problems:
            warnings.warn(f"{problem.split(';')[0]}; falling back to {payload['path']} "
                          f"(iteration {payload.get('iteration')})", CheckpointFallbackWarning, stacklevel=2)
        return payload
    raise CheckpointError(f"run folder {path} must hold a readable checkpoint, got none of {len(candidates)} "
                          f"({' | '.join(problems)}); start a fresh run (--overwrite) or restore a checkpoint")


def build_model(cfg: TrainConfig, input_dims: dict[str, int]) -> ActorCritic:
    """The ActorCritic of a method, with input widths {leader, follower, critic}."""
    spec = get_method(cfg.method)
    ce_coef = resolve_ce_coef(spec, cfg.ce_coef)
    return ActorCritic(input_dims["leader"], input_dims["follower"], input_dims["critic"], tuple(cfg.hidden_dims),
                       cfg.init_std, follower_predicts_leader=ce_coef > 0, value_norm_beta=cfg.value_norm_beta,
                       normalize_observations=cfg.obs_norm)


def load_weights(module: torch.nn.Module, state: dict, payload: dict, what: str = "model") -> None:
    """``module.load_state_dict(state)``, or a one-line :class:`CheckpointError` naming the file."""
    try:
        module.load_state_dict(state)
    except (RuntimeError, ValueError, KeyError) as error:
        cfg = payload.get("config", {})
        raise CheckpointError(
            f"checkpoint {payload.get('path', '?')} {what} must fit the {cfg.get('method')!r} network its config "
            f"describes (hidden_dims {cfg.get('hidden_dims')}, inputs {payload.get('input_dims')}), got other "
            f"weights ({_mismatch(error)}); the file mixes methods or runs: use a checkpoint written by colf-mb train") from None


def _mismatch(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    lines = lines[1:] if len(lines) > 1 and lines[0].startswith("Error(s) in loading") else lines
    return (lines[0][:200] + (f" and {len(lines) - 1} more" if len(lines) > 1 else "")) if lines else type(error).__name__


def widen_inputs(payload: dict, sources: dict[str, str], input_dims: dict[str, int]) -> dict:
    """The weights of checkpoint ``payload`` for a network whose inputs are ``sources`` / ``input_dims``
    ({leader, follower, critic}), where each source is the checkpoint's own or one that extends it
    (:data:`physics.observations.EXTENDS`, e.g. ``follower_motion`` extends ``follower``).

    A widened role's first layer gets zero weights for the extra inputs, and its observation
    normaliser mean 0 and variance 1 for them, so the network computes what the checkpoint's did until
    training moves those weights. The normaliser's sample count is one for all inputs: with the
    statistics refit (``init_from_obs_stats``) the first rollout sets the new inputs' too; kept, they fold
    on behind the checkpoint's count, so the new inputs stay close to their raw units (m/s for the box's
    velocity). Raises ``ValueError`` (one line) for any other difference.
    """
    from physics.observations import EXTENDS

    theirs_sources, theirs_dims = payload.get("sources", {}), payload.get("input_dims", {})
    state = dict(payload["model"])
    for role in ("leader", "follower", "critic"):
        ours, theirs = sources[role], theirs_sources.get(role)
        if ours == theirs and input_dims[role] == theirs_dims.get(role):
            continue
        if theirs is None or EXTENDS.get(ours.split(":")[0]) != theirs or ":" in ours:
            raise ValueError(f"init_from checkpoint {payload.get('path', '?')} has {role} observations {theirs!r} "
                             f"({theirs_dims.get(role)} inputs), this run {ours!r} ({input_dims[role]}); a fine-tune may only "
                             f"add inputs to a group it extends ({', '.join(f'{a} extends {b}' for a, b in EXTENDS.items())})")
        extra = input_dims[role] - int(theirs_dims[role])
        weight = state[f"{role}.net.0.weight"]
        state[f"{role}.net.0.weight"] = torch.cat([weight, weight.new_zeros(weight.shape[0], extra)], 1)
        for name, fill in (("mean", 0.0), ("var", 1.0)):
            key = f"{role}.normalizer.{name}"
            state[key] = torch.cat([state[key], state[key].new_full((extra,), fill)])
    return state


def config_from_checkpoint(payload: dict) -> TrainConfig:
    try:
        cfg = TrainConfig.from_dict(payload["config"])
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"checkpoint {payload.get('path', '?')} must hold a valid training config, got "
                              f"{_first_line(error).split(': ', 1)[-1]}; use a checkpoint written by colf-mb train") from None
    return cfg


def model_from_checkpoint(payload: dict, device: str | torch.device = "cpu") -> tuple[ActorCritic, TrainConfig]:
    cfg = config_from_checkpoint(payload)
    model = build_model(cfg, payload["input_dims"]).to(device)
    load_weights(model, payload["model"], payload)
    model.eval()
    return model, cfg
