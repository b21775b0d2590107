"""The rigid-contact model: Pinocchio parameters against closed form, and predictions against Newton."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import torch

from controllers.model import (
    GRAVITY,
    RigidTransportModel,
    TransportParams,
    build_composite,
    build_pinocchio_model,
    coriolis,
    friction_wrench,
    nominal_attach_poses,
    planning_dynamics,
    rk4_step,
)
from tests.helpers import make_env

PARAMS = TransportParams.from_physics()
SLOTS = nominal_attach_poses(PARAMS, gap=0.0005)  # 0.5 mm gap: reset_to latches both robots


def test_params_come_from_physics():
    from physics.robots import GRAVITY as PHYSICS_G, BaseRobotParams

    robot = BaseRobotParams()
    assert GRAVITY == PHYSICS_G
    assert PARAMS.traction_force == pytest.approx(0.8 * 12.0 * 9.81)  # mu_feet m g
    assert PARAMS.tau == robot.tau and PARAMS.observer_tau == robot.observer_tau
    # slip speed of Newton's regularised friction: mu g / 80 = 6.1 cm/s at mu = 0.5
    assert PARAMS.friction_smoothing == pytest.approx(0.5 * 9.81 / 80.0)


def test_composite_mass_matrix_matches_closed_form():
    """Box (11 kg, 0.59 m square) + two 12 kg robots at (-0.595, -+0.2): parallel-axis by hand."""
    comp = build_composite(PARAMS, SLOTS)
    m_box, m_r = 11.0, 12.0
    x_r = -(0.295 + 0.3 + 0.0005)
    izz_box = m_box * (0.59**2 + 0.59**2) / 12.0
    izz_r = m_r * (0.6**2 + 0.3**2) / 12.0
    izz_o = izz_box + 2 * (izz_r + m_r * (x_r**2 + 0.2**2))
    mass = m_box + 2 * m_r
    com_x = 2 * m_r * x_r / mass
    expected = np.array([[mass, 0.0, 0.0], [0.0, mass, mass * com_x], [0.0, mass * com_x, izz_o]])
    np.testing.assert_allclose(comp.mass_matrix, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(comp.mass_matrix_inv @ comp.mass_matrix, np.eye(3), atol=1e-12)
    # contact Jacobian of robot 0: its velocity = v + w x r (robot frame = box frame, yaw 0)
    np.testing.assert_allclose(comp.contact_jacobians[0], [[1, 0, 0.2], [0, 1, x_r], [0, 0, 1]], atol=1e-12)
    # the least-squares wrench split reproduces the composite wrench
    wrench = np.array([30.0, -5.0, 4.0])
    split = comp.wrench_split @ wrench
    np.testing.assert_allclose(sum(comp.contact_jacobians[i].T @ split[3 * i : 3 * i + 3] for i in range(2)), wrench, atol=1e-9)


def test_coriolis_matches_pinocchio():
    import pinocchio as pin

    slots = SLOTS.copy()
    slots[1, 2] = 0.4  # a yawed robot makes the composite's COM and inertia asymmetric
    comp = build_composite(PARAMS, slots)
    model, _ = build_pinocchio_model(PARAMS, slots)
    nu = np.array([0.3, -0.2, 0.7])
    expected = pin.nonLinearEffects(model, model.createData(), pin.neutral(model), nu)
    np.testing.assert_allclose(np.asarray(coriolis(ca.DM(comp.mass_matrix), ca.DM(nu))).ravel(), expected, atol=1e-10)


def test_friction_is_coulomb_when_sliding():
    """Sliding at 0.5 m/s (8x the slip speed): |F| = mu m g within 1 %, no torque; pure spin: only torque."""
    f = np.asarray(friction_wrench(PARAMS, ca.DM([0.5, 0.0, 0.0]))).ravel()
    assert f[0] == pytest.approx(-0.5 * 11.0 * 9.81, rel=0.01)
    assert abs(f[1]) < 1e-9 and abs(f[2]) < 1e-9
    spin = np.asarray(friction_wrench(PARAMS, ca.DM([0.0, 0.0, 2.0]))).ravel()
    corner = np.hypot(0.295, 0.295)
    assert abs(spin[0]) < 1e-9 and spin[2] == pytest.approx(-0.5 * 11.0 * 9.81 * corner, rel=0.01)


def test_planning_model_is_first_order_twist_tracking():
    """nu follows nu_cmd with tau: after one tau from rest, 1 - e^-1 of the command (RK4, fine steps)."""
    x, c = ca.SX.sym("x", 6), ca.SX.sym("c", 3)
    f = ca.Function("f", [x, c, ca.SX.sym("p", 1)], [planning_dynamics(PARAMS, x, c)])
    state = ca.DM.zeros(6)
    state = rk4_step(f, state, ca.DM([0.5, 0.0, 0.0]), ca.DM(0), PARAMS.tau, 50)
    assert float(state[3]) == pytest.approx(0.5 * (1 - np.exp(-1.0)), rel=1e-6)
    assert float(state[0]) == pytest.approx(0.5 * PARAMS.tau * np.exp(-1.0), rel=1e-5)


def _attached_episode(commands: np.ndarray, contact: str) -> np.ndarray:
    """Box poses [T+1, 3] in Newton from the nominal slots under robot commands [T, 2, 3] (50 Hz)."""
    env = make_env(contact=contact, scenario="one_goal")
    env.reset()
    env.reset_to(torch.zeros(1, 3), torch.tensor(SLOTS[None], dtype=torch.float32), torch.tensor([[[4.0, 0.0]]]))
    if contact == "attached":
        assert env.latched.all()
    poses = [env.object_pose[0].numpy().copy()]
    for u in commands:
        _, _, terminated, _, _ = env.step(torch.tensor(u[None], dtype=torch.float32))
        assert not terminated.any()
        poses.append(env.object_pose[0].numpy().copy())
    return np.asarray(poses, dtype=float)


def _consistent_commands(comp) -> np.ndarray:
    """1 s of commands consistent with one rigid twist: 0.5 s straight, then curving."""
    twists = [np.array([0.5, 0.0, 0.0]) if k < 25 else np.array([0.4, 0.1, 0.4]) for k in range(50)]
    return np.stack([np.stack([comp.contact_jacobians[i] @ t for i in range(2)]) for t in twists]), np.stack(twists)


def test_full_model_predicts_attached_newton_within_5cm():
    comp = build_composite(PARAMS, SLOTS)
    model = RigidTransportModel(PARAMS, dt=0.02, substeps=4)
    consistent, _ = _consistent_commands(comp)
    leader_only = np.tile(np.array([[0.5, 0.1, 0.3], [0.0, 0.0, 0.0]]), (50, 1, 1))  # robots fight
    for commands in (consistent, leader_only):
        newton = _attached_episode(commands, "attached")
        predicted = model.simulate(np.zeros(12), commands.reshape(50, 6), comp)[:, :3]
        error = np.linalg.norm(newton[:, :2] - predicted[:, :2], axis=1)
        assert np.linalg.norm(newton[-1, :2]) > 0.1  # the box did move
        assert error.max() < 0.05, f"max position error {error.max():.3f} m"


def test_planning_model_predicts_attached_newton_within_5cm():
    """The NMPC's own model (twist tracking) on consistent commands, discretised as the NMPC does."""
    comp = build_composite(PARAMS, SLOTS)
    commands, twists = _consistent_commands(comp)
    newton = _attached_episode(commands, "attached")
    x, c = ca.SX.sym("x", 6), ca.SX.sym("c", 3)
    f = ca.Function("f", [x, c, ca.SX.sym("p", 1)], [planning_dynamics(PARAMS, x, c)])
    state, predicted = ca.DM.zeros(6), [np.zeros(3)]
    for k in range(0, 50, 5):  # the NMPC's 0.1 s intervals, one RK4 step each
        state = rk4_step(f, state, ca.DM(twists[k]), ca.DM(0), 0.1, 1)
        predicted.append(np.asarray(state[:3]).ravel())
    error = np.linalg.norm(newton[::5, :2] - np.asarray(predicted)[:, :2], axis=1)
    assert error.max() < 0.05, f"max position error {error.max():.3f} m"


def test_free_contact_breaks_the_model_when_pulling():
    """Both robots back away at 0.3 m/s for 1 s: the rigid model drags the box along, Newton's
    free box stays where it is."""
    comp = build_composite(PARAMS, SLOTS)
    pull = np.tile(np.array([[-0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]]), (50, 1, 1))
    newton = _attached_episode(pull, "free")
    predicted = RigidTransportModel(PARAMS, dt=0.02, substeps=4).simulate(np.zeros(12), pull.reshape(50, 6), comp)
    assert predicted[-1, 0] < -0.2  # the model: the box follows the robots
    assert abs(newton[-1, 0]) < 0.01  # Newton: it does not
    assert np.linalg.norm(newton[-1, :2] - predicted[-1, :2]) > 0.2


def test_params_validation_lists_fields():
    with pytest.raises(ValueError, match="box_mass must be a finite number > 0"):
        TransportParams.from_physics(box_mass=-1.0)
    with pytest.raises(ValueError, match="box_friction must be a finite number >= 0"):
        TransportParams.from_physics(box_friction=float("nan"))
    with pytest.raises(ValueError, match="valid:.*box_mass"):
        PARAMS.replace(box_weight=3.0)
