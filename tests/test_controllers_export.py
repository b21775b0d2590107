"""Exported MPC artifacts, loaded in a fresh process, reproduce the live planners; the CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers.bench import make_controller
from controllers.export import export_mpc, robot_commands
from controllers.linear_mpc import LinearMPCSolver
from controllers.model import TransportParams

ROOT = Path(__file__).resolve().parents[1]
STARTS = ([-1.0, 0.1, 0.1, 0.0, 0.0, 0.0], [-0.5, -0.3, -0.2, 0.3, 0.05, 0.1], [0.0, 0.2, 0.3, 0.6, -0.1, -0.2])

FRESH_PROCESS = """
import json, sys
import numpy as np
from controllers.export import load_artifact, robot_commands
folder, data = sys.argv[1], np.load(sys.argv[2])
artifact = load_artifact(folder)
out = []
for p, w0 in zip(data["p"], data["w0"]):
    twist, _, ok = artifact.solve(p) if artifact.manifest["kind"] == "linear" else artifact.solve(p, w0)
    out.append({"ok": ok, "commands": robot_commands(p, twist, artifact.manifest).tolist()})
print(json.dumps(out))
"""


def _live_planner(kind: str, solver: str | None = None):
    """The planner the live controller of ``kind`` builds for the nominal box (with ``solver``)."""
    controller = make_controller(kind, solver=solver)
    return controller.make_planner(TransportParams.from_physics())


@pytest.mark.parametrize("kind", ["lf_mpc", "centralised_mpc", "linear_mpc"])
def test_exported_artifact_reproduces_live_controller(kind, tmp_path):
    """The artifact's solver, run in a fresh process, gives the live planner's commands. The leader's
    live default (osqp_sqp) is not a CasADi plugin: its artifact holds the live retry solver (IPOPT),
    compared exactly with a live IPOPT planner, and the default's own plans agree with it to the
    NLP tolerances (dual_tol 1e-3: a few 1e-4 m/s)."""
    manifest = export_mpc(kind, tmp_path / "artifact")
    default = _live_planner(kind)
    exported_solver = manifest.get("plugin")
    planner = _live_planner(kind, exported_solver) if kind == "lf_mpc" and exported_solver != default.options.solver else default
    nmpc = planner.nmpc if isinstance(planner, LinearMPCSolver) else planner
    assert (tmp_path / "artifact" / "README.md").read_text().startswith("# Exported")
    ps = np.stack([nmpc.nominal_parameters(x0) for x0 in STARTS])
    live = []
    for p in ps:
        result = planner.solve(p[:6], p[6:69], p[69:71], p[71:74], p[74:77])  # cold start, as exported
        assert result.success, result.status
        live.append(robot_commands(p, result.twist0, {"mode": nmpc.mode, **_layout(nmpc)}))
    np.savez(tmp_path / "inputs.npz", p=ps, w0=np.stack([nmpc.initial_guess(p[:6]) for p in ps]))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", FRESH_PROCESS, str(tmp_path / "artifact"), str(tmp_path / "inputs.npz")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    exported = json.loads(done.stdout.strip().splitlines()[-1])
    for live_cmd, out in zip(live, exported):
        assert out["ok"]
        np.testing.assert_allclose(np.asarray(out["commands"]), live_cmd, atol=1e-6, rtol=0)
    if planner is not default:
        assert manifest["live_solver"] == default.options.solver == "osqp_sqp" and manifest["plugin"] == "ipopt"
        for p, out in zip(ps, exported):
            result = default.solve(p[:6], p[6:69], p[69:71], p[71:74], p[74:77])
            assert result.success, result.status
            own = robot_commands(p, result.twist0, {"mode": nmpc.mode, **_layout(nmpc)})
            np.testing.assert_allclose(own, np.asarray(out["commands"]), atol=5e-3, rtol=0)


def _layout(nmpc):
    from controllers.export import _layout as layout

    return layout(nmpc)


def test_cli_bench_and_export_reject_unknown_controllers():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for args in (["bench", "mpc", "--controller", "swarm", "--json"], ["export", "mpc", "--controller", "swarm", "--out", "/tmp/x"]):
        done = subprocess.run([sys.executable, "-m", "colf_mb", *args], capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode != 0
        assert "valid" in done.stderr and "lf_mpc" in done.stderr and "linear_mpc" in done.stderr


def test_cli_bench_mpc_json():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "colf_mb", "bench", "mpc", "--controller", "linear_mpc", "--horizon", "10",
                           "--episode-s", "9", "--json"], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["solver"] == "osqp" and out["horizon"] == 10
    assert out["solves"] > 0 and out["failures"] <= out["solves"]
    assert 0 < out["median_ms"] <= out["p95_ms"] and out["qp_median_ms"] > 0
