"""A training run's folder: refusing to start over an earlier run, clearing it, tidying on resume.

A run folder holds ``config.json``, ``scalars.jsonl`` (one JSON line per logged iteration),
TensorBoard ``events.out.tfevents.*`` files and ``checkpoints/`` (``model_<iteration>.pt``,
``final.pt`` and, while one is being written, its ``.<name>.tmp-<pid>`` temporary), and, while a
process trains it, ``training.json`` (that process's host and pid: :func:`mark_training`).
"""

from __future__ import annotations

import json
import os
import socket
import time
import warnings
from pathlib import Path

from rl.checkpoint import remove_stale_temporaries

SCALARS = "scalars.jsonl"
TRAINING = "training.json"
"""The marker a training process keeps in its run folder while it runs (see :func:`is_training`)."""
FOREIGN_MARKER_STALE_S = 900.0
"""[s] another host's ``training.json`` not refreshed for this long is taken for a dead trainer's (the
trainer refreshes it every iteration, :func:`refresh_training`; an iteration takes seconds)."""


def run_files(run_dir: str | Path) -> list[Path]:
    """The files of a run in ``run_dir`` (nothing else in the folder counts or is touched)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return []
    files = [run_dir / name for name in ("config.json", SCALARS) if (run_dir / name).is_file()]
    files += sorted(run_dir.glob("events.out.tfevents.*"))
    checkpoints = run_dir / "checkpoints"
    if checkpoints.is_dir():
        files += sorted(p for p in checkpoints.iterdir() if p.is_file() and (p.suffix == ".pt" or ".tmp-" in p.name))
    return files


def check_fresh(run_dir: str | Path, overwrite: bool) -> None:
    """Refuse to start a new run in a folder that holds one, unless ``overwrite``."""
    found = run_files(run_dir)
    if found and not overwrite:
        names = ", ".join(str(p.relative_to(run_dir)) for p in found[:4]) + (" ..." if len(found) > 4 else "")
        raise ValueError(f"run folder {run_dir} must not hold a run for a fresh start, got {len(found)} run files ({names}); "
                         f"continue it with --resume {run_dir}, start over with --overwrite, or pick another --run-name")


def clear(run_dir: str | Path) -> list[Path]:
    """Delete the run files of ``run_dir`` (see :func:`run_files`); returns them."""
    found = run_files(run_dir)
    for path in found:
        path.unlink(missing_ok=True)
    checkpoints = Path(run_dir) / "checkpoints"
    if checkpoints.is_dir() and not any(checkpoints.iterdir()):
        checkpoints.rmdir()
    return found


def truncate_scalars(run_dir: str | Path, env_steps: int) -> int:
    """Keep the lines of ``scalars.jsonl`` up to ``env_steps`` (a resumed checkpoint's), so that
    iterations re-done after a resume are not logged twice; returns the number of lines dropped.
    A line that is not JSON (a write cut by a kill) is dropped with a warning."""
    path = Path(run_dir) / SCALARS
    if not path.is_file():
        return 0
    kept, dropped, broken = [], 0, 0
    for line in path.read_text().splitlines():
        try:
            steps = json.loads(line)["env_steps"]
        except (ValueError, KeyError, TypeError):
            broken += 1
            continue
        if steps <= env_steps:
            kept.append(line)
        else:
            dropped += 1
    if broken:
        warnings.warn(f"{path}: dropped {broken} unreadable line(s) (a write cut off by a kill)", stacklevel=2)
    if dropped or broken:
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        tmp.write_text("".join(line + "\n" for line in kept))
        os.replace(tmp, path)
    return dropped + broken


def tidy(run_dir: str | Path, env_steps: int) -> None:
    """On opening a run (fresh or resumed at ``env_steps``): delete temporaries of dead writers and
    the scalar log lines after ``env_steps``. TensorBoard's ``purge_step`` does the same for events."""
    remove_stale_temporaries(Path(run_dir) / "checkpoints")
    remove_stale_temporaries(run_dir)
    truncate_scalars(run_dir, env_steps)


def mark_training(run_dir: str | Path) -> None:
    """Write ``training.json`` (this host and process id) into ``run_dir``: the run is being trained."""
    path = Path(run_dir) / TRAINING
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps({"host": socket.gethostname(), "pid": os.getpid()}) + "\n")
    os.replace(tmp, path)


def refresh_training(run_dir: str | Path) -> None:
    """Set the modification time of ``run_dir``'s ``training.json`` to now (the trainer is alive); a
    missing marker is left missing."""
    try:
        os.utime(Path(run_dir) / TRAINING)
    except FileNotFoundError:
        pass


def clear_training(run_dir: str | Path) -> None:
    """Remove this process's ``training.json`` (the run's training stopped); another process's is kept."""
    path = Path(run_dir) / TRAINING
    try:
        mark = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    if mark.get("host") == socket.gethostname() and mark.get("pid") == os.getpid():
        path.unlink(missing_ok=True)


def is_training(run_dir: str | Path, foreign_stale_s: float = FOREIGN_MARKER_STALE_S) -> bool:
    """Whether a process is training the run in ``run_dir`` now: its ``training.json`` exists and,
    when it names this host, that process is alive (a killed training leaves a stale marker); one
    from another host counts while it was refreshed within ``foreign_stale_s`` [s]."""
    path = Path(run_dir) / TRAINING
    try:
        mark = json.loads(path.read_text())
        modified = path.stat().st_mtime
    except (OSError, ValueError):
        return False
    if mark.get("host") != socket.gethostname():
        return time.time() - modified < foreign_stale_s
    try:
        os.kill(int(mark["pid"]), 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    except (KeyError, TypeError, ValueError):
        return False
    return True
