"""Planar rigid-contact model of the box with two robots attached at their contact frames.

The model-based baselines assume what the CoLF paper calls rigid contact: each robot's base is
welded to the box at the relative pose it has when pushing starts. The system is then one planar
rigid body (box + two robots) driven by the robots' locomotion wrenches and resisted by box-ground
Coulomb friction.

Pipeline (acados / do-mpc style: the model lives here, solvers are built from it elsewhere):

1. :class:`TransportParams` holds the physical constants (masses, sizes, the locomotion layer's
   time constant and traction limit, friction). :func:`TransportParams.from_physics` takes them
   from ``physics/`` so that the controller's model and the simulator never disagree by copy.
2. :func:`build_composite` builds a Pinocchio model: a planar joint for the box, the two robot
   bodies appended to it at their attachment placements, one frame per contact. From it we take,
   numerically, the composite mass matrix ``M`` [3, 3] (body coordinates of the box joint) and the
   contact Jacobians ``J_i`` [3, 3] (box twist -> robot i's planar twist in its own base frame).
   Both are constant in body coordinates, which is why a planar joint is the right choice.
3. :func:`continuous_dynamics` writes the equations of motion in CasADi, with ``M`` and ``J_i``
   as numeric *parameters* (so one compiled solver serves any attachment geometry).

State ``x`` [6]: box pose (X [m], Y [m], theta [rad]) in the world, and the box twist in its own
frame (vx_b [m/s], vy_b [m/s], omega [rad/s]) at the box centre.
Robot command ``u_i`` [3]: (vx, vy [m/s], wz [rad/s]) in robot i's base frame (the env's action).

Robot wrench (the env's locomotion law, see ``physics``): robot i tracks its command with a
first-order response of time constant ``tau``, i.e. the force it applies is
``F_i = m_r (v_cmd - v_i) / tau`` saturated at the traction limit, and the yaw torque
``T_i = I_r (wz_cmd - wz_i) / tau`` saturated likewise. With the robot welded to the box, ``v_i``
is the box's motion seen at the contact, ``J_i @ nu``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

STATE_DIM = 6
COMMAND_DIM = 3
GRAVITY = 9.81  # [m/s^2]


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class TransportParams:
    """Physical constants of the rigid-contact model (SI units).

    box_mass [kg], box_size (x, y, z) [m], box_friction (box-ground Coulomb coefficient [-]),
    robot_mass [kg], robot_size (length, width, height) [m] of the trunk used for the robot's
    inertia, robot_yaw_inertia [kg m^2] (None: from ``robot_size`` as a solid box),
    tau [s] locomotion time constant, traction_force [N] limit on |F_i|, yaw_torque_limit [N m],
    command_limit (vx, vy [m/s], wz [rad/s]), friction_smoothing [m/s] the velocity scale of the
    sqrt-regularised Coulomb law (smaller = closer to Coulomb, stiffer for the solver).
    """

    box_mass: float = 11.0
    box_size: tuple[float, float, float] = (0.59, 0.59, 0.35)
    box_friction: float = 0.5
    robot_mass: float = 12.0
    robot_size: tuple[float, float, float] = (0.6, 0.3, 0.3)
    robot_yaw_inertia: float | None = None
    tau: float = 0.1
    traction_force: float = 0.6 * 12.0 * GRAVITY
    yaw_torque_limit: float = 20.0
    command_limit: tuple[float, float, float] = (1.0, 1.0, 1.0)
    friction_smoothing: float = 0.05

    def __post_init__(self) -> None:
        for name in ("box_mass", "robot_mass", "tau", "traction_force", "yaw_torque_limit", "friction_smoothing"):
            _check_positive(name, getattr(self, name))
        if not (math.isfinite(self.box_friction) and self.box_friction >= 0.0):
            raise ValueError(f"box_friction must be a finite number >= 0, got {self.box_friction!r}")
        for name in ("box_size", "robot_size", "command_limit"):
            values = getattr(self, name)
            if len(values) != 3:
                raise ValueError(f"{name} must have 3 entries, got {values!r}")
            for v in values:
                _check_positive(f"each entry of {name}", float(v))
        if self.robot_yaw_inertia is not None:
            _check_positive("robot_yaw_inertia", self.robot_yaw_inertia)

    @property
    def robot_izz(self) -> float:
        """Robot yaw inertia about its base [kg m^2]."""
        if self.robot_yaw_inertia is not None:
            return self.robot_yaw_inertia
        length, width, _ = self.robot_size
        return self.robot_mass * (length**2 + width**2) / 12.0

    def replace(self, **changes) -> "TransportParams":
        """Copy with some fields changed; unknown names raise and list the valid ones."""
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise ValueError(f"unknown TransportParams field(s) {unknown}; valid: {sorted(valid)}")
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Composite:
    """Numeric parameters of the composite body, from Pinocchio.

    mass_matrix [3, 3] in box-joint body coordinates (vx_b, vy_b, omega about the box centre) and
    its inverse mass_matrix_inv [3, 3] (Pinocchio's ``computeMinverse``; passing it as a parameter
    keeps a symbolic 3x3 solve out of the solver's expression graph); contact_jacobians [2, 3, 3]: robot i's planar twist (vx, vy, wz) in its base frame equals
    ``contact_jacobians[i] @ nu``; attach_poses [2, 3]: robot i's pose (x [m], y [m], yaw [rad])
    in the box frame.
    """

    mass_matrix: np.ndarray
    mass_matrix_inv: np.ndarray
    contact_jacobians: np.ndarray
    attach_poses: np.ndarray

    def as_vector(self) -> np.ndarray:
        """Flat parameter vector [36] = M, M^-1, J_0, J_1 (each 3x3, row-major)."""
        return np.concatenate([self.mass_matrix.ravel(), self.mass_matrix_inv.ravel(), self.contact_jacobians.reshape(-1)])


COMPOSITE_PARAM_DIM = 36


def _planar_placement(pose) -> "pin.SE3":
    import pinocchio as pin

    x, y, yaw = (float(v) for v in pose)
    return pin.SE3(pin.utils.rotate("z", yaw), np.array([x, y, 0.0]))


def build_pinocchio_model(params: TransportParams, attach_poses: np.ndarray, robots_attached=(True, True)):
    """Pinocchio model: planar joint (the box) with the attached robots welded to it.

    attach_poses [2, 3]: robot poses (x [m], y [m], yaw [rad]) in the box frame. A robot with
    ``robots_attached[i] == False`` still gets its contact frame (for the Jacobian) but adds no
    inertia. Returns (model, frame_ids) with one OP_FRAME per robot contact.
    """
    import pinocchio as pin

    model = pin.Model()
    box_joint = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "box")
    model.appendBodyToJoint(box_joint, pin.Inertia.FromBox(params.box_mass, *params.box_size), pin.SE3.Identity())
    length, width, height = params.robot_size
    robot_inertia = pin.Inertia.FromBox(params.robot_mass, length, width, height)
    if params.robot_yaw_inertia is not None:  # keep mass and COM, set the yaw entry the env uses
        inertia = robot_inertia.inertia.copy()
        inertia[2, 2] = params.robot_yaw_inertia
        robot_inertia = pin.Inertia(params.robot_mass, np.zeros(3), inertia)
    frame_ids = []
    for i, pose in enumerate(np.asarray(attach_poses, dtype=float)):
        placement = _planar_placement(pose)
        if robots_attached[i]:
            model.appendBodyToJoint(box_joint, robot_inertia, placement)
        frame = pin.Frame(f"contact_{i}", box_joint, 0, placement, pin.FrameType.OP_FRAME)
        frame_ids.append(model.addFrame(frame))
    return model, frame_ids


def build_composite(params: TransportParams, attach_poses, robots_attached=(True, True)) -> Composite:
    """Composite mass matrix and contact Jacobians of the welded system, taken from Pinocchio.

    attach_poses [2, 3] (x [m], y [m], yaw [rad]) of each robot in the box frame.
    """
    import pinocchio as pin

    attach_poses = np.asarray(attach_poses, dtype=float).reshape(2, 3)
    model, frame_ids = build_pinocchio_model(params, attach_poses, robots_attached)
    data = model.createData()
    q = pin.neutral(model)  # body coordinates: M and J do not depend on the box's world pose
    mass_matrix = pin.crba(model, data, q)
    mass_matrix = np.triu(mass_matrix) + np.triu(mass_matrix, 1).T  # crba fills the upper triangle
    mass_matrix_inv = pin.computeMinverse(model, data, q)
    mass_matrix_inv = np.triu(mass_matrix_inv) + np.triu(mass_matrix_inv, 1).T
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    planar_rows = [0, 1, 5]  # vx, vy, wz of the 6D twist
    jacobians = np.stack(
        [pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)[planar_rows, :] for fid in frame_ids]
    )
    return Composite(
        mass_matrix=mass_matrix, mass_matrix_inv=mass_matrix_inv, contact_jacobians=jacobians, attach_poses=attach_poses
    )


def unpack_composite(p):
    """Inverse of :meth:`Composite.as_vector` for CasADi symbols: (M, M^-1, [J_0, J_1]), 3x3 each."""
    blocks = [ca.reshape(p[9 * i : 9 * i + 9], 3, 3).T for i in range(4)]
    return blocks[0], blocks[1], blocks[2:4]


def coriolis(mass_matrix, nu):
    """Velocity-product terms b(nu) [3] of ``M nu_dot + b = wrench`` for a planar body.

    With body twist nu = (v, omega) at the box centre, the body momentum is (h, L) = M nu and
    Newton-Euler in the moving frame gives b = (-omega h_y, omega h_x, v_x h_y - v_y h_x).
    Checked against ``pinocchio.nonLinearEffects`` in the tests.
    """
    h = ca.mtimes(mass_matrix, nu)
    vx, vy, omega = nu[0], nu[1], nu[2]
    return ca.vertcat(-omega * h[1], omega * h[0], vx * h[1] - vy * h[0])


def smooth_saturate_norm(vec, limit, sharpness: float = 8.0):
    """Smooth norm clip: vec * (1 + (|vec|/limit)^p)^(-1/p); within 0.1 % of vec below limit/2."""
    ratio_sq = ca.sumsqr(vec) / limit**2
    return vec * (1.0 + ratio_sq ** (sharpness / 2.0)) ** (-1.0 / sharpness)


def box_patch_points(params: TransportParams) -> np.ndarray:
    """Four friction sample points [4, 2] in the box frame [m].

    They sit at (+-s, +-s) with s = 0.3826 a / sqrt(2), so that each carries a quarter of the
    box's weight and a pure spin gives the same friction torque as a uniform pressure on the
    a x a footprint (mean distance from the centre 0.3826 a).
    """
    side = 0.5 * (params.box_size[0] + params.box_size[1])
    s = 0.3826 * side / math.sqrt(2.0)
    return np.array([[s, s], [-s, s], [-s, -s], [s, -s]])


def friction_wrench(params: TransportParams, nu):
    """Box-ground friction [3] (Fx_b, Fy_b [N], Tz [N m]) from sqrt-regularised Coulomb.

    Each patch point p with velocity w = v + omega x p gets -mu N/4 w / sqrt(|w|^2 + eps^2).
    """
    normal_per_point = params.box_friction * params.box_mass * GRAVITY / 4.0
    eps_sq = params.friction_smoothing**2
    total = ca.DM.zeros(3)
    for px, py in box_patch_points(params):
        wx = nu[0] - nu[2] * py
        wy = nu[1] + nu[2] * px
        scale = -normal_per_point / ca.sqrt(wx**2 + wy**2 + eps_sq)
        fx, fy = scale * wx, scale * wy
        total = total + ca.vertcat(fx, fy, px * fy - py * fx)
    return total


def robot_wrench(params: TransportParams, command, robot_twist, saturate: bool = True):
    """Locomotion wrench (Fx, Fy [N], Tz [N m]) of one robot in its base frame.

    command, robot_twist: [3] (vx, vy, wz) in the robot's base frame. Force
    m_r (v_cmd - v)/tau and torque I_r (wz_cmd - wz)/tau, each smoothly saturated at its limit
    when ``saturate`` (the NMPC turns it off for robots whose commands it constrains to the
    traction octagon: there the linear law is exact and the solver sees no saturation curvature).
    """
    force = params.robot_mass * (command[0:2] - robot_twist[0:2]) / params.tau
    torque = params.robot_izz * (command[2] - robot_twist[2]) / params.tau
    if saturate:
        force = smooth_saturate_norm(force, params.traction_force)
        torque = smooth_saturate_norm(torque, params.yaw_torque_limit)
    return ca.vertcat(force, torque)


TRACTION_POLYGON_ANGLES = (0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4)


def traction_polygon(params: TransportParams, command, robot_twist):
    """Linear form of the traction bound |F_i| <= traction_force, in velocity units.

    Returns (rows [4], bound [m/s]): the command's tracking error e = v_cmd - v (base frame)
    projected on 4 directions; |row| <= bound for all rows keeps m_r |e| / tau inside the
    inscribed octagon of the traction circle (at most 7.6 % conservative). Linear constraints
    keep the SQP's QPs free of linearisation error (a quadratic version made qrqp cycle).
    """
    ex = command[0] - robot_twist[0]
    ey = command[1] - robot_twist[1]
    rows = ca.vertcat(*[math.cos(a) * ex + math.sin(a) * ey for a in TRACTION_POLYGON_ANGLES])
    bound = params.traction_force * params.tau / params.robot_mass * math.cos(math.pi / 8)
    return rows, bound


def continuous_dynamics(params: TransportParams, x, commands, p_composite, active=(True, True), saturate=(True, True)):
    """x_dot [6] for state x [6], robot commands [6] (robot 0 then robot 1), composite params [36].

    ``active[i] == False`` drops robot i's wrench (a robot that is not attached);
    ``saturate[i]`` applies the traction saturation to robot i (see :func:`robot_wrench`).
    """
    mass_matrix, mass_matrix_inv, jacobians = unpack_composite(p_composite)
    nu = x[3:6]
    wrench = friction_wrench(params, nu)
    for i in range(2):
        if active[i]:
            twist_i = ca.mtimes(jacobians[i], nu)
            wrench = wrench + ca.mtimes(jacobians[i].T, robot_wrench(params, commands[3 * i : 3 * i + 3], twist_i, saturate[i]))
    nu_dot = ca.mtimes(mass_matrix_inv, wrench - coriolis(mass_matrix, nu))
    theta = x[2]
    c, s = ca.cos(theta), ca.sin(theta)
    pose_dot = ca.vertcat(c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2])
    return ca.vertcat(pose_dot, nu_dot)


def rk4_step(f, x, u, p, dt: float, substeps: int):
    """``substeps`` classical Runge-Kutta steps of length dt/substeps under zero-order-hold u."""
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x, u, p)
        k2 = f(x + 0.5 * h * k1, u, p)
        k3 = f(x + 0.5 * h * k2, u, p)
        k4 = f(x + h * k3, u, p)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


class RigidTransportModel:
    """CasADi functions of the rigid-contact model.

    ``f(x [6], u [6], p [36]) -> x_dot [6]`` continuous dynamics and
    ``step(x, u, p) -> x_next`` over one control interval ``dt`` [s] (RK4, ``substeps``).
    """

    def __init__(self, params: TransportParams | None = None, dt: float = 0.1, substeps: int = 2):
        self.params = params or TransportParams()
        _check_positive("dt", dt)
        if not (isinstance(substeps, int) and substeps >= 1):
            raise ValueError(f"substeps must be an int >= 1, got {substeps!r}")
        self.dt, self.substeps = float(dt), substeps
        x = ca.SX.sym("x", STATE_DIM)
        u = ca.SX.sym("u", 2 * COMMAND_DIM)
        p = ca.SX.sym("p", COMPOSITE_PARAM_DIM)
        self.f = ca.Function("f", [x, u, p], [continuous_dynamics(self.params, x, u, p)], ["x", "u", "p"], ["xdot"])
        x_next = rk4_step(self.f, x, u, p, self.dt, self.substeps)
        self.step = ca.Function("step", [x, u, p], [x_next], ["x", "u", "p"], ["x_next"])

    def simulate(self, x0, commands, composite: Composite, fine_substeps: int = 20) -> np.ndarray:
        """Open-loop prediction: states [T+1, 6] for commands [T, 6] held for dt each.

        Integrated with ``fine_substeps`` RK4 steps per interval (an accurate reference, not
        the solver's discretisation).
        """
        p = composite.as_vector()
        states = [np.asarray(x0, dtype=float).ravel()]
        for u in np.asarray(commands, dtype=float):
            x = ca.DM(states[-1])
            x = rk4_step(self.f, x, ca.DM(u), ca.DM(p), self.dt, fine_substeps)
            states.append(np.asarray(x).ravel())
        return np.stack(states)


def world_to_body_twist(yaw, world_twist):
    """Box twist (vx, vy [m/s], wz) world frame -> box frame; numpy, shapes [...]."""
    yaw = np.asarray(yaw, dtype=float)
    world_twist = np.asarray(world_twist, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    vx = c * world_twist[..., 0] + s * world_twist[..., 1]
    vy = -s * world_twist[..., 0] + c * world_twist[..., 1]
    return np.stack([vx, vy, world_twist[..., 2]], axis=-1)


def relative_pose(base_pose, pose):
    """Pose (x, y, yaw) [..., 3] of ``pose`` expressed in the frame of ``base_pose`` (numpy)."""
    base_pose = np.asarray(base_pose, dtype=float)
    pose = np.asarray(pose, dtype=float)
    c, s = np.cos(base_pose[..., 2]), np.sin(base_pose[..., 2])
    dx = pose[..., 0] - base_pose[..., 0]
    dy = pose[..., 1] - base_pose[..., 1]
    dyaw = np.arctan2(np.sin(pose[..., 2] - base_pose[..., 2]), np.cos(pose[..., 2] - base_pose[..., 2]))
    return np.stack([c * dx + s * dy, -s * dx + c * dy, dyaw], axis=-1)


def nominal_attach_poses(params: TransportParams, lateral_offset: float = 0.2, gap: float = 0.0) -> np.ndarray:
    """Pushing slots [2, 3] in the box frame: both robots behind the -x face, facing +x.

    Robot 0 (leader) at y = -lateral_offset, robot 1 at +lateral_offset; the robot base (its
    centre) sits half a robot length plus ``gap`` [m] behind the face.
    """
    back = -(0.5 * params.box_size[0] + 0.5 * params.robot_size[0] + gap)
    return np.array([[back, -lateral_offset, 0.0], [back, lateral_offset, 0.0]])
