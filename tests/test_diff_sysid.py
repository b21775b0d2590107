"""System identification through the differentiable simulator (colf_mb.sysid, colf-mb sysid)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from colf_mb.sysid import SysIdLog, excitation_commands, identify, synthetic_log


@pytest.fixture(scope="module")
def short_log():
    """2.5 s (two push-and-release cycles) made by the environment with an 8 kg box, mu = 0.4."""
    return synthetic_log(8.0, 0.4, duration_s=2.5)


def test_excitation_pattern():
    c = excitation_commands(2.5, 0.02, speeds=(1.0, 0.8))
    assert c.shape == (125, 2, 3)
    # per 1.26 s cycle: push 0.6 s at the cycle's speed, stand 0.36 s, walk back at 0.3 m/s for 0.3 s
    assert torch.all(c[0:30, 0, 0] == 1.0) and torch.all(c[30:48, 0, 0] == 0.0) and torch.all(c[48:63, 0, 0] == 0.3)
    assert torch.all(c[63:93, 0, 0] == 0.8) and torch.all(c[93:111, 0, 0] == 0.0) and torch.all(c[111:, 0, 0] == 0.3)
    assert torch.all(c[:, 1] == 0.0) and torch.all(c[:, 0, 1:] == 0.0)


def test_log_round_trip_and_validation(short_log, tmp_path):
    path = tmp_path / "push.npz"
    short_log.save(path)
    back = SysIdLog.load(path)
    assert back.steps == short_log.steps == 125
    for name in ("commands", "object_pose", "object_velocity", "robot_pose", "robot_velocity"):
        assert np.array_equal(getattr(back, name), getattr(short_log, name))
    assert back.dt == pytest.approx(0.02) and back.contact == "free"
    # the push moved the box (several decimetres over two cycles) and it starts at rest
    assert short_log.object_pose[-1, 0] - short_log.object_pose[0, 0] > 0.5
    assert np.abs(short_log.object_velocity[0]).max() < 1e-6
    with pytest.raises(ValueError, match=r"object_pose must have shape \[126, 7\]"):
        SysIdLog(0.02, 4, short_log.commands, short_log.object_pose[:-1], short_log.object_velocity,
                 short_log.robot_pose, short_log.robot_velocity)
    np.savez(tmp_path / "bad.npz", dt=0.02)
    with pytest.raises(ValueError, match="missing commands"):
        SysIdLog.load(tmp_path / "bad.npz")


def test_sysid_recovers_mass_and_friction(short_log):
    result = identify(short_log, starts=((11.0, 0.5), (6.0, 0.3)), iterations=25, progress=False)
    assert result.mass == pytest.approx(8.0, rel=0.10)
    assert result.friction == pytest.approx(0.4, rel=0.10)
    assert result.loss < 0.2 * result.initial_loss


def test_sysid_rejects_a_log_at_another_rate(short_log):
    wrong = SysIdLog(0.01, 4, short_log.commands, short_log.object_pose, short_log.object_velocity,
                     short_log.robot_pose, short_log.robot_velocity)
    with pytest.raises(ValueError, match="dt=0.01"):
        identify(wrong, iterations=1, progress=False)


def test_cli_sysid_json(short_log, tmp_path):
    from typer.testing import CliRunner

    from colf_mb.cli import app

    path = tmp_path / "push.npz"
    short_log.save(path)
    out = CliRunner().invoke(app, ["sysid", "--log", str(path), "--iterations", "2", "--json"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.output.strip().splitlines()[-1])
    assert set(data) >= {"mass", "friction", "loss", "initial_loss", "iterations", "log_steps"}
    assert data["iterations"] == 2 and data["log_steps"] == 125
    assert data["loss"] <= data["initial_loss"]  # the best iterate includes the start
    bad = CliRunner().invoke(app, ["sysid", "--json"])
    assert bad.exit_code != 0 and "exactly one of --log FILE or --synthetic" in bad.output
