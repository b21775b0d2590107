"""What machine a figure was measured on: CPU model and instruction sets, GPU name, versions.

Every CPU figure the project reports names the CPU model (speed, and which precision is fast,
depend on it: bfloat16 matmuls are about twice as fast as float32 on a CPU with AMX or
AVX-512-BF16, and tens of times slower on one with AVX2 only). ``python -m physics.hardware``
prints the summary that ``.ci/run`` records before the tests.
"""

from __future__ import annotations

import functools
import os
import platform

BF16_MATRIX_FLAGS = ("amx_bf16", "avx512_bf16")
"""/proc/cpuinfo flags of CPU units that multiply bfloat16 matrices natively (Intel AMX,
AVX-512-BF16 on Intel Cooper Lake+ and AMD Zen 4+)."""

CORE_PACKAGES = ("warp-lang", "newton", "torch", "casadi", "osqp", "pin", "numpy")
"""Distributions whose versions a CI run and a results folder record."""


@functools.lru_cache(maxsize=None)
def _cpuinfo() -> tuple[str, frozenset[str]]:
    model, flags = "", frozenset()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                key = key.strip()
                if key == "model name" and not model:
                    model = value.strip()
                elif key == "flags" and not flags:
                    flags = frozenset(value.split())
                if model and flags:
                    break
    except OSError:  # not Linux: the platform module's name, and no flags
        pass
    return model or platform.processor() or platform.machine(), flags


def cpu_model() -> str:
    """The CPU's model name, e.g. ``AMD EPYC 7B12`` (``/proc/cpuinfo``; the platform's name elsewhere)."""
    return _cpuinfo()[0]


def cpu_flags() -> frozenset[str]:
    """The CPU's instruction-set flags (empty where ``/proc/cpuinfo`` is missing)."""
    return _cpuinfo()[1]


def cpu_vector_isa() -> str:
    """The widest vector and matrix extensions present, e.g. ``avx2`` or ``avx512f, amx_bf16``."""
    found = [f for f in ("avx2", "avx512f", "avx512_bf16", "amx_bf16") if f in cpu_flags()]
    return ", ".join(found) or "no AVX2"


def cpu_has_bf16_matmul() -> bool:
    """True where the CPU has bfloat16 matrix units (:data:`BF16_MATRIX_FLAGS`)."""
    return any(flag in cpu_flags() for flag in BF16_MATRIX_FLAGS)


def bf16_is_fast(device: str) -> bool:
    """Whether bfloat16 matmuls make the PPO update faster than float32 on ``device``: on a CPU with
    bfloat16 matrix units (:func:`cpu_has_bf16_matmul`). Not on CUDA: the update's small networks
    are bound by kernel launches there, and bfloat16 autocast adds cast kernels (H200, 16,384
    environments, 2026-12-13: 1,062,949 env-steps/s in bfloat16 against 1,227,892 in float32)."""
    return not device.startswith("cuda") and cpu_has_bf16_matmul()


def device_name(device: str) -> str:
    """The card's name on CUDA; on the CPU its model, vector extensions and torch's thread count."""
    import torch

    if device.startswith("cuda"):
        return torch.cuda.get_device_name(torch.device(device))
    return f"{cpu_model()} ({cpu_vector_isa()}; {torch.get_num_threads()} torch threads)"


def machine_description() -> str:
    """CPU model, core count and load average (a shared 2-core CPU's timings depend on its load)."""
    load = ", load %.2f %.2f %.2f" % os.getloadavg() if hasattr(os, "getloadavg") else ""
    return f"{cpu_model()} ({cpu_vector_isa()}), {os.cpu_count()} cores{load}"


def versions() -> dict[str, str]:
    """Installed versions of :data:`CORE_PACKAGES` (``missing`` for one that is not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in CORE_PACKAGES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "missing"
    return out


def main() -> None:
    print("versions: " + ", ".join(f"{n} {v}" for n, v in versions().items()) + f", Python {platform.python_version()}")
    print(f"CPU: {machine_description()}; bfloat16 matrix units: {'yes' if cpu_has_bf16_matmul() else 'no'}")


if __name__ == "__main__":
    main()
