"""Validation shared by the controllers' frozen option dataclasses (NMPC options, OSQP settings,
follower gains, approach geometry)."""

from __future__ import annotations

import math
from dataclasses import fields
from typing import ClassVar


class StrictOptions:
    """Mixin of the option dataclasses: ``create(**kwargs)`` is the constructor, except that unknown
    names raise and list the valid ones. Subclasses name what they hold in ``option_noun`` (e.g.
    ``"NMPC option"``) and which number fields must be > 0 in ``positive`` (every other ``float``
    field must be >= 0); the dataclass's ``__post_init__`` checks them (:meth:`check_numbers`)."""

    option_noun: ClassVar[str] = "option"
    positive: ClassVar[tuple[str, ...] | str] = ()
    """Fields that must be > 0, or ``"all"`` (every float field)."""

    def __post_init__(self) -> None:
        self.check_numbers()

    def check_numbers(self) -> None:
        """Every ``float`` field a finite number >= 0, or > 0 where :attr:`positive` names it."""
        names = [f.name for f in fields(self) if f.type in ("float", float)]
        check_nonnegative(self, names, strictly=names if self.positive == "all" else self.positive)

    @classmethod
    def create(cls, **kwargs):
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ValueError(f"unknown {cls.option_noun}(s) {unknown}; valid: {valid}")
        return cls(**kwargs)


def check_nonnegative(options, names, strictly=()) -> None:
    """Each field in ``names`` must be a finite number >= 0, or > 0 if it is in ``strictly``."""
    for name in names:
        value = getattr(options, name)
        strict = name in strictly
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0 or (strict and value == 0):
            raise ValueError(f"{name} must be a finite number {'> 0' if strict else '>= 0'}, got {value!r}")
