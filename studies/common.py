"""What every study shares: its results folder, provenance, tables and bootstrap intervals."""

from __future__ import annotations

import csv
import json
import subprocess
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np


def code_version() -> str:
    """``git describe`` of the checkout the study ran from (``unknown`` outside git)."""
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=root, capture_output=True, text=True, timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def device_description(device: str) -> str:
    from physics.hardware import device_name

    return device_name(device)


@dataclass
class ResultsFolder:
    """A study's output folder; ``provenance.json`` holds configuration, code version and device."""

    path: Path

    @classmethod
    def create(cls, root: str | Path, study: str, config: dict, device: str) -> "ResultsFolder":
        path = Path(root) / study
        path.mkdir(parents=True, exist_ok=True)
        provenance = {
            "study": study,
            "config": config,
            "code_version": code_version(),
            "device": device,
            "device_name": device_description(device),
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        }
        (path / "provenance.json").write_text(json.dumps(provenance, indent=2))
        return cls(path)

    def write_rows(self, name: str, rows: list[dict]) -> Path:
        """Write ``rows`` as ``name.csv`` and ``name.md`` (Markdown table); the columns are every key of
        any row, in first-seen order, empty where a row lacks one."""
        if not rows:
            raise ValueError(f"no rows to write for {name}")
        keys = _keys(rows)
        with open(self.path / f"{name}.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=keys, restval="")
            writer.writeheader()
            writer.writerows(rows)
        (self.path / f"{name}.md").write_text(markdown_table(rows))
        return self.path / f"{name}.csv"

    def write_summary(self, line: str) -> str:
        (self.path / "summary.txt").write_text(line + "\n")
        return line


def checked_subset(name: str, chosen, valid) -> list:
    """``chosen`` as a list, or ValueError unless it is a non-empty subset of ``valid`` (named ``name``)."""
    chosen, valid = list(chosen), list(valid)
    if not chosen or any(c not in valid for c in chosen):
        raise ValueError(f"{name} must be a non-empty subset of {', '.join(valid)}, got {chosen}")
    return chosen


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.3g}"
    return str(v)


def _keys(rows: list[dict]) -> list[str]:
    return list(dict.fromkeys(k for r in rows for k in r))


def markdown_table(rows: list[dict]) -> str:
    keys = _keys(rows)
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r[k]) if k in r else "" for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def bootstrap_ci(values, statistic=np.mean, n_boot: int = 2000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``statistic`` over trials."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        raise ValueError("bootstrap_ci needs at least one value")
    rng = np.random.default_rng(seed)
    stats = statistic(values[rng.integers(0, values.size, size=(n_boot, values.size))], axis=1)
    lo, hi = np.quantile(stats, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)
