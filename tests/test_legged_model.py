"""The Go1-class description loads in Newton and Pinocchio from the same file, with the same dynamics."""

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
import newton  # noqa: E402
import warp as wp  # noqa: E402

from physics import legged  # noqa: E402
from physics.legged import GO1_MJCF, LeggedRobotParams  # noqa: E402


def _configs(count: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    p = LeggedRobotParams()
    lo = np.tile([p.abduction_range[0], p.hip_range[0], p.knee_range[0]], 4)
    hi = np.tile([p.abduction_range[1], min(p.hip_range[1], 2.5), p.knee_range[1]], 4)
    for _ in range(count):
        q = np.zeros(19)
        quat = rng.normal(size=4)
        q[:3] = rng.uniform(-1.0, 1.0, 3)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(lo, hi)
        yield q


def test_newton_and_pinocchio_agree_on_mass_matrix_and_gravity():
    builder = newton.ModelBuilder()
    builder.add_mjcf(str(GO1_MJCF))
    model = builder.finalize("cpu")
    assert model.joint_dof_count == 18 and model.body_count == 13
    pm = pin.buildModelFromMJCF(str(GO1_MJCF))
    data = pm.createData()
    assert pm.nq == 19 and pm.nv == 18
    state = model.state()
    for q in _configs(5):
        state.joint_q.assign(q.astype(np.float32))
        newton.eval_fk(model, state.joint_q, state.joint_qd, state)
        H = wp.zeros((1, 18, 18), dtype=float)
        g = wp.zeros(18, dtype=float)
        newton.eval_inverse_dynamics_passive(model, state, mass_matrix=H, gravity_force=g)
        H, g = H.numpy()[0].astype(np.float64), g.numpy().astype(np.float64)
        M = pin.crba(pm, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        if "armature" in dir(pm) and abs(M[6, 6] - H[6, 6]) > 1e-3:  # Pinocchio versions differ on adding armature in crba
            M = M + np.diag(pm.armature)
        G = pin.computeGeneralizedGravity(pm, data, q)
        # the 12 leg joints: same coordinates in both (the free joints' velocity conventions differ)
        legs = slice(6, 18)
        assert np.abs(H[legs, legs] - M[legs, legs]).max() <= 0.01 * np.abs(M[legs, legs]).max()
        assert np.allclose(np.diag(H)[legs], np.diag(M)[legs], rtol=0.01)
        assert np.abs(g[legs] - G[legs]).max() <= 0.01 * np.abs(G[legs]).max() + 1e-6
        # total mass: the translational block is m I in both conventions
        assert H[0, 0] == pytest.approx(M[0, 0], rel=0.01)
        assert H[0, 0] == pytest.approx(LeggedRobotParams().mass, rel=1e-3)


def test_description_limits_match_the_published_numbers():
    builder = newton.ModelBuilder()
    builder.add_mjcf(str(GO1_MJCF))
    p = LeggedRobotParams()
    effort = np.asarray(builder.joint_effort_limit[6:]).reshape(4, 3)
    assert np.allclose(effort, [[p.torque_limit_hip, p.torque_limit_hip, p.torque_limit_knee]] * 4, rtol=1e-6)
    lower = np.asarray(builder.joint_limit_lower[6:]).reshape(4, 3)
    upper = np.asarray(builder.joint_limit_upper[6:]).reshape(4, 3)
    assert np.allclose(lower, [[p.abduction_range[0], p.hip_range[0], p.knee_range[0]]] * 4, atol=1e-6)
    assert np.allclose(upper, [[p.abduction_range[1], p.hip_range[1], p.knee_range[1]]] * 4, atol=1e-6)
    masses = np.asarray(builder.body_mass)
    assert masses[0] == pytest.approx(5.204) and masses.sum() == pytest.approx(p.mass, rel=1e-4)


@wp.kernel
def _feet_by_leg_fk(body_q: wp.array[wp.transform], joint_q: wp.array[float], trunk: int, q_start: int,
                    hip_x: float, hip_y: float, l1: float, l2: float, l3: float, feet: wp.array[wp.vec3]):
    leg = wp.tid()
    qs = q_start + 3 * leg
    q = wp.vec3(joint_q[qs], joint_q[qs + 1], joint_q[qs + 2])
    foot = legged.hip_position(leg, hip_x, hip_y) + legged.leg_fk(q, legged.leg_side(leg), l1, l2, l3)
    feet[leg] = wp.transform_point(body_q[trunk], foot)


def test_leg_fk_puts_the_feet_where_newtons_forward_kinematics_puts_the_calves_ends():
    """physics.legged.leg_fk (the trot's and the learned policy's load observer's foot positions)
    against Newton's forward kinematics of the description: foot-sphere centre = calf frame's
    (0, 0, -calf_length), for 5 random trunk poses and joint angles; within 1e-5 m."""
    p = LeggedRobotParams()
    builder = newton.ModelBuilder()
    builder.add_mjcf(str(GO1_MJCF))
    model = builder.finalize("cpu")
    assert [model.body_label[3 + 3 * leg].split("/")[-1] for leg in range(4)] == ["FR_calf", "FL_calf", "RR_calf", "RL_calf"]
    for q in _configs(5, seed=3):
        state = model.state()
        joint_q = wp.array(q.astype(np.float32), dtype=float, device="cpu")
        newton.eval_fk(model, joint_q, model.joint_qd, state)
        feet = wp.zeros(4, dtype=wp.vec3, device="cpu")
        wp.launch(_feet_by_leg_fk, dim=4, device="cpu", inputs=[state.body_q, joint_q, 0, 7, p.hip_x, p.hip_y, p.thigh_offset,
                                                                 p.thigh_length, p.calf_length], outputs=[feet])
        body_q = state.body_q.numpy()
        for leg in range(4):
            calf = body_q[3 + 3 * leg]
            x, y, z, w = calf[3:]
            rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            foot = calf[:3] + rot @ np.array([0.0, 0.0, -p.calf_length])
            assert np.abs(feet.numpy()[leg] - foot).max() < 1e-5, (leg, feet.numpy()[leg], foot)
