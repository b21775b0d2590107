"""NaN/Inf checks that stop training and name where the bad value came from.

Rollout tensors are checked on the device without a host sync per step: a flag per source
remembers the first rollout step that was not finite, and :meth:`RolloutFiniteMonitor.raise_if_bad`
reads the flags once per iteration. Losses are checked per minibatch, before the optimiser step,
so a non-finite loss never reaches the parameters.
"""

from __future__ import annotations

import math

import torch


class NonFiniteError(FloatingPointError):
    """Training met NaN or Inf; the message names the source."""


class RolloutFiniteMonitor:
    """Remembers, per named source, the first rollout step whose tensor held NaN or Inf."""

    def __init__(self, device: torch.device | str):
        self.device = torch.device(device)
        self._first_bad: dict[str, torch.Tensor] = {}

    def reset(self) -> None:
        for flag in self._first_bad.values():
            flag.fill_(-1)

    def observe(self, source: str, tensor: torch.Tensor, step: int) -> None:
        flag = self._first_bad.get(source)
        if flag is None:
            flag = self._first_bad[source] = torch.full((), -1, dtype=torch.long, device=self.device)
        bad = ~torch.isfinite(tensor).all()
        flag.copy_(torch.where(bad & (flag < 0), torch.full_like(flag, step), flag))

    def raise_if_bad(self, iteration: int) -> None:
        if not self._first_bad:
            return
        names = list(self._first_bad)
        steps = torch.stack([self._first_bad[n] for n in names]).tolist()
        bad = [(name, step) for name, step in zip(names, steps) if step >= 0]
        if bad:
            where = "; ".join(f"{name} (first at rollout step {step})" for name, step in bad)
            raise NonFiniteError(f"non-finite values in iteration {iteration}: {where}")


def raise_if_nonfinite(values: dict[str, float], context: str) -> None:
    """Raise naming every entry of ``values`` that is NaN or Inf."""
    bad = [name for name, value in values.items() if not math.isfinite(value)]
    if bad:
        raise NonFiniteError(f"non-finite {', '.join(bad)} ({context}); "
                             + ", ".join(f"{n}={values[n]}" for n in bad))
