"""C compilation for the controllers: the system compiler, shared libraries, compiled CasADi functions.

:func:`compile_shared` builds the exported MPC artifacts (:mod:`controllers.export`);
:func:`compiled_function` turns a CasADi function into compiled C, cached on disk, for the QP data
of the linear MPC and of the leader's SQP solver (:mod:`controllers.linear_mpc`,
:mod:`controllers.sqp_osqp`). Both need a C compiler (``cc`` or ``gcc``).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import casadi as ca


def find_compiler() -> str:
    """Path of the system C compiler (``cc``, else ``gcc``); raises if there is none."""
    for name in ("cc", "gcc"):
        path = shutil.which(name)
        if path:
            return path
    raise RuntimeError("no C compiler found (looked for 'cc' and 'gcc' on PATH)")


def compile_shared(sources: list[Path], output: Path, includes: list[Path] = (), flags: tuple[str, ...] = ("-O1",)) -> None:
    """Compile C ``sources`` into the shared library ``output``; a failure raises with the compiler's message."""
    cmd = [find_compiler(), *flags, "-fPIC", "-shared", *[str(s) for s in sources], *[f"-I{i}" for i in includes], "-o", str(output), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {output.name} failed:\n{' '.join(cmd)}\n{done.stderr[-4000:]}")


COMPILE_FLAGS = ("-O2",)


def compiled_function(function: ca.Function, flags: tuple[str, ...] = COMPILE_FLAGS) -> ca.Function:
    """``function`` as CasADi-generated C, compiled with the system C compiler
    (:func:`compile_shared`) and loaded with ``casadi.external``: the same outputs, evaluated
    about 4x faster than CasADi's SX virtual machine (0.0026 vs 0.012 ms for ``qp_data`` here, warm,
    2026-12-13; 0.04-0.06 ms inside the closed-loop bench, whose physics step and the controller's
    torch work evict the caches).

    The library is cached by a hash of the source and the flags, in ``$COLF_MB_CACHE`` (default
    ``~/.cache/colf-mb``)/casadi: compiling the horizon-20 QP takes about 6 s, once per distinct
    function. No compiler, or a failed compilation, raises (``LinearMPC(compiled=False)`` evaluates
    the SX function instead).
    """
    import hashlib
    import os
    import tempfile
    from pathlib import Path

    cache = Path(os.environ.get("COLF_MB_CACHE", Path.home() / ".cache" / "colf-mb")) / "casadi"
    cache.mkdir(parents=True, exist_ok=True)
    name = function.name()
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        generator.add(function)
        generator.generate(tmp + os.sep)
        source = Path(tmp) / f"{name}.c"
        digest = hashlib.sha256(source.read_bytes() + " ".join((find_compiler(), *flags)).encode()).hexdigest()[:20]
        library = cache / f"{name}_{digest}.so"
        if not library.exists():
            partial = Path(tmp) / library.name
            compile_shared([source], partial, flags=flags)
            os.replace(partial, library)  # atomic: concurrent builds of the same function are safe
    return ca.external(name, str(library))
