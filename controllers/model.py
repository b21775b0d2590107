"""Planar rigid-contact model of the box with two robots attached at their contact frames.

The model-based baselines assume what the CoLF paper calls rigid contact: each robot's base is
welded to the box at the relative pose it has when pushing starts. The system is then one planar
rigid body (box + two robots) driven by the robots' locomotion wrenches and resisted by box-ground
Coulomb friction.

Pipeline (acados / do-mpc style: the model lives here, solvers are built from it elsewhere):

1. :class:`TransportParams` holds the physical constants. :meth:`TransportParams.from_physics`
   takes them from ``physics/`` (robot, locomotion layer, box, friction gain), so the controller's
   model and the simulator never disagree by a copied number.
2. :func:`build_composite` builds a Pinocchio model: a planar joint for the box, the two robot
   bodies appended to it at their attachment placements, one frame per contact. From it we take,
   numerically, the composite mass matrix ``M`` [3, 3] (body coordinates of the box joint), its
   inverse, and the contact Jacobians ``J_i`` [3, 3] (box twist -> robot i's planar twist in its
   own base frame). All are constant in body coordinates, which is why a planar joint is used.
3. :func:`continuous_dynamics` writes the equations of motion in CasADi with these matrices as
   numeric *parameters* (one compiled solver serves any attachment geometry).

State ``x`` [12]: box pose (X [m], Y [m], theta [rad]) in the world; box twist in its own frame at
the box centre (vx_b [m/s], vy_b [m/s], omega [rad/s]); each robot's locomotion load estimate in
its base frame (l_x, l_y [N], l_z [N m]), robot 0 then robot 1.
Robot command ``u_i`` [3]: (vx, vy [m/s], wz [rad/s]) in robot i's base frame (the env's action).

Robot wrench: the env's locomotion layer (``physics.kernels.base_robot_drive``), written in the
robot's base frame with its twist ``v_i = J_i nu`` (welded to the box):

    F_i = sat_Fmax( m_r (u_xy - v_xy) / tau - l_xy ),   T_i = sat_Tmax( I_r (u_w - v_w) / tau - l_z )
    l_dot = (F_ext - l) / tau_obs - omega x l,           F_ext = diag(m_r, m_r, I_r) a_i - (F_i, T_i)

where ``a_i`` is robot i's acceleration (from the composite's) and ``F_ext`` the load that the
robot's disturbance observer estimates (low-passed with ``tau_obs``). The observer is what makes a
pushing robot keep its commanded speed until the traction limit; it acts as integral action, so
it has to be in the model (a model with the bare tracking law m_r (u - v) / tau under-predicts the
pushed box's speed by about half).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

STATE_DIM = 12
POSE_DIM = 3
COMMAND_DIM = 3
GRAVITY = 9.81  # [m/s^2]; physics.robots.GRAVITY is checked equal in the tests


def _check_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class TransportParams:
    """Physical constants of the rigid-contact model (SI units). Build with :meth:`from_physics`.

    box_mass [kg]; box_size (x, y, z) [m]; box_friction box-ground Coulomb coefficient [-];
    friction_smoothing [m/s] velocity scale of the sqrt-regularised Coulomb law at each of the
    box's four corner contacts; robot_mass [kg]; robot_size (length, width, height) [m] of the
    collision envelope; robot_izz [kg m^2] robot yaw inertia; tau [s] locomotion time constant;
    observer_tau [s] the load observer's low-pass time constant; traction_force [N] limit on
    |(F_x, F_y)|; yaw_torque_limit [N m]; command_limit (vx, vy [m/s], wz [rad/s]).
    """

    box_mass: float
    box_size: tuple[float, float, float]
    box_friction: float
    friction_smoothing: float
    robot_mass: float
    robot_size: tuple[float, float, float]
    robot_izz: float
    tau: float
    observer_tau: float
    traction_force: float
    yaw_torque_limit: float
    command_limit: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("box_mass", "robot_mass", "robot_izz", "tau", "observer_tau", "traction_force", "yaw_torque_limit", "friction_smoothing"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.box_friction) and self.box_friction >= 0.0):
            raise ValueError(f"box_friction must be a finite number >= 0, got {self.box_friction!r}")
        for name in ("box_size", "robot_size", "command_limit"):
            values = getattr(self, name)
            if len(values) != 3 or any(not (math.isfinite(float(v)) and float(v) > 0.0) for v in values):
                raise ValueError(f"{name} must be 3 finite numbers > 0, got {values!r}")

    @classmethod
    def from_physics(cls, box_mass: float | None = None, box_friction: float | None = None) -> "TransportParams":
        """Constants of ``physics`` (``BaseRobotParams``, ``BOX_SIZE``, ``FRICTION_GAIN_PER_KG``).

        box_mass [kg] and box_friction [-] default to ``physics.EnvConfig``'s defaults. The friction
        smoothing matches the simulator's regularised Coulomb law: Newton's SemiImplicit contact is
        viscous with gain kf = FRICTION_GAIN_PER_KG * m per corner below its slip speed, and the
        sqrt law mu N/4 * v / sqrt(v^2 + eps^2) has the same slope at eps = mu g / (4 kf / m).
        """
        from physics.config import EnvConfig
        from physics.robots import BaseRobotParams
        from physics.scene import BOX_SIZE, FRICTION_GAIN_PER_KG

        defaults = EnvConfig()
        box_mass = defaults.box_mass if box_mass is None else box_mass
        box_friction = defaults.box_friction if box_friction is None else box_friction
        _check_positive("box_mass", box_mass)
        if not (isinstance(box_friction, (int, float)) and math.isfinite(box_friction) and box_friction >= 0):
            raise ValueError(f"box_friction must be a finite number >= 0, got {box_friction!r}")
        robot = BaseRobotParams()
        slip_speed = box_friction * GRAVITY / (4.0 * FRICTION_GAIN_PER_KG)
        return cls(
            box_mass=float(box_mass),
            box_size=tuple(float(v) for v in BOX_SIZE),
            box_friction=float(box_friction),
            friction_smoothing=max(slip_speed, 1e-3),  # mu = 0: no friction, any positive eps is exact
            robot_mass=robot.mass,
            robot_size=(robot.length, robot.width, robot.envelope_top - robot.envelope_bottom),
            robot_izz=robot.inertia_diag[2],
            tau=robot.tau,
            observer_tau=robot.observer_tau,
            traction_force=robot.traction_limit,
            yaw_torque_limit=robot.yaw_torque_limit,
            command_limit=(robot.max_speed, robot.max_speed, robot.max_yaw_rate),
        )

    def replace(self, **changes) -> "TransportParams":
        """Copy with some fields changed; unknown names raise and list the valid ones."""
        valid = [f.name for f in dataclasses.fields(self)]
        unknown = sorted(set(changes) - set(valid))
        if unknown:
            raise ValueError(f"unknown TransportParams field(s) {unknown}; valid: {valid}")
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

    @property
    def wrench_split(self) -> np.ndarray:
        """[6, 3]: least-squares robot wrenches (F_0; F_1) that sum (through J_i^T) to a composite wrench."""
        return np.linalg.pinv(np.concatenate([j.T for j in self.contact_jacobians], axis=1))

    @property
    def leader_wrench_map(self) -> np.ndarray:
        """[3, 3] J_0^-T: the leader's wrench (its base frame) that produces a composite wrench alone."""
        return np.linalg.inv(self.contact_jacobians[0]).T

    def as_vector(self) -> np.ndarray:
        """Flat parameter vector [63]: M, M^-1, J_0, J_1 (3x3 each), wrench_split (6x3), J_0^-T (3x3); row-major."""
        parts = [self.mass_matrix, self.mass_matrix_inv, *self.contact_jacobians, self.wrench_split, self.leader_wrench_map]
        return np.concatenate([np.asarray(m).ravel() for m in parts])


COMPOSITE_PARAM_DIM = 63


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
    robot_inertia = pin.Inertia.FromBox(params.robot_mass, *params.robot_size)
    inertia = robot_inertia.inertia.copy()
    inertia[2, 2] = params.robot_izz  # the yaw entry the simulator uses (planar model: only Izz matters)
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


def unpack_wrench_maps(p):
    """(wrench_split [6x3], leader_wrench_map [3x3]) from a composite parameter vector."""
    split = ca.reshape(p[36:54], 3, 6).T
    leader = ca.reshape(p[54:63], 3, 3).T
    return split, leader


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


def box_corner_points(params: TransportParams) -> np.ndarray:
    """The box's four bottom corners [4, 2] in the box frame [m]: where Newton's box-plane contacts act."""
    hx, hy = 0.5 * params.box_size[0], 0.5 * params.box_size[1]
    return np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])


def friction_wrench(params: TransportParams, nu):
    """Box-ground friction [3] (Fx_b, Fy_b [N], Tz [N m]) from sqrt-regularised Coulomb.

    Each corner p with velocity w = v + omega x p carries a quarter of the box's weight and gets
    -mu N/4 w / sqrt(|w|^2 + eps^2) (eps = params.friction_smoothing).
    """
    normal_per_point = params.box_friction * params.box_mass * GRAVITY / 4.0
    eps_sq = params.friction_smoothing**2
    total = ca.DM.zeros(3)
    for px, py in box_corner_points(params):
        wx = nu[0] - nu[2] * py
        wy = nu[1] + nu[2] * px
        scale = -normal_per_point / ca.sqrt(wx**2 + wy**2 + eps_sq)
        fx, fy = scale * wx, scale * wy
        total = total + ca.vertcat(fx, fy, px * fy - py * fx)
    return total


def drive_demand(params: TransportParams, command, robot_twist, load):
    """Unsaturated locomotion effort (F_x, F_y [N], T_z [N m]) of one robot, base frame.

    command, robot_twist, load: [3] each (see the module docstring).
    """
    force = params.robot_mass * (command[0:2] - robot_twist[0:2]) / params.tau - load[0:2]
    torque = params.robot_izz * (command[2] - robot_twist[2]) / params.tau - load[2]
    return ca.vertcat(force, torque)


def robot_wrench(params: TransportParams, command, robot_twist, load, saturate: bool = True):
    """Applied locomotion wrench [3] of one robot, base frame: :func:`drive_demand` saturated.

    ``saturate=False`` is for robots whose demand a solver keeps inside the traction limits by
    constraints (:func:`traction_polygon`): there the unsaturated law is exact and the solver sees
    no saturation curvature.
    """
    demand = drive_demand(params, command, robot_twist, load)
    if not saturate:
        return demand
    force = smooth_saturate_norm(demand[0:2], params.traction_force)
    torque = smooth_saturate_norm(demand[2], params.yaw_torque_limit)
    return ca.vertcat(force, torque)


TRACTION_POLYGON_ANGLES = (0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4)


def traction_polygon(params: TransportParams, command, robot_twist, load):
    """Traction limits on one robot's demand (:func:`drive_demand`): (rows [5], bounds [5]).

    Linear in the command, the twist and the load, so SQP subproblems see them exactly.
    """
    return wrench_bounds_rows(params, drive_demand(params, command, robot_twist, load))


def _cross_z(omega, vec):
    """omega e_z x (vec_x, vec_y) for planar vectors."""
    return ca.vertcat(-omega * vec[1], omega * vec[0])


def continuous_dynamics(params: TransportParams, x, commands, p_composite, saturate=(True, True)):
    """x_dot [12] for state x [12], robot commands [6] (robot 0 then robot 1), composite params [36].

    ``saturate[i]`` applies the traction saturation to robot i (see :func:`robot_wrench`).
    """
    mass_matrix, mass_matrix_inv, jacobians = unpack_composite(p_composite)
    nu = x[3:6]
    omega = nu[2]
    twists, wrenches, loads = [], [], []
    total = friction_wrench(params, nu) - coriolis(mass_matrix, nu)
    for i in range(2):
        load = x[6 + 3 * i : 9 + 3 * i]
        twist = ca.mtimes(jacobians[i], nu)
        wrench = robot_wrench(params, commands[3 * i : 3 * i + 3], twist, load, saturate[i])
        total = total + ca.mtimes(jacobians[i].T, wrench)
        twists.append(twist)
        wrenches.append(wrench)
        loads.append(load)
    nu_dot = ca.mtimes(mass_matrix_inv, total)
    load_dots = []
    for i in range(2):
        accel = ca.mtimes(jacobians[i], nu_dot)  # robot i's twist rate in its (rotating) base frame
        accel_lin = accel[0:2] + _cross_z(omega, twists[i][0:2])
        external = ca.vertcat(params.robot_mass * accel_lin, params.robot_izz * accel[2]) - wrenches[i]
        load_dot = (external - loads[i]) / params.observer_tau
        load_dots.append(load_dot - ca.vertcat(_cross_z(omega, loads[i][0:2]), 0.0))
    c, s = ca.cos(x[2]), ca.sin(x[2])
    pose_dot = ca.vertcat(c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], omega)
    return ca.vertcat(pose_dot, nu_dot, *load_dots)


PLAN_STATE_DIM = 6


def planning_dynamics(params: TransportParams, x, twist_cmd):
    """x_dot [6] of the planning model for x = (X, Y, theta, nu) [6] and a commanded twist [3].

    The planning model is the limit of :func:`continuous_dynamics` that the locomotion layer's
    load observer produces: a robot welded to the box keeps tracking its command with the
    first-order response ``tau`` whatever the load, until its traction limit. If both robots get
    commands consistent with one rigid twist (u_i = J_i nu_cmd), the composite therefore follows
    nu_dot = (nu_cmd - nu) / tau, and the rigid-body dynamics only decide the wrenches the robots
    must supply (:func:`required_wrench`), which the planners keep inside the traction limits.
    Checked against the Newton simulation and the full model in the tests.
    """
    nu = x[3:6]
    c, s = ca.cos(x[2]), ca.sin(x[2])
    pose_dot = ca.vertcat(c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], nu[2])
    return ca.vertcat(pose_dot, (twist_cmd - nu) / params.tau)


def required_wrench(params: TransportParams, p_composite, nu, nu_dot):
    """Wrench [3] (Fx_b, Fy_b [N], Tz [N m]) the robots must apply to the composite for nu_dot.

    M nu_dot + b(nu) - W_friction(nu), in box-frame coordinates at the box centre; M from Pinocchio.
    """
    mass_matrix, _, _ = unpack_composite(p_composite)
    return ca.mtimes(mass_matrix, nu_dot) + coriolis(mass_matrix, nu) - friction_wrench(params, nu)


def wrench_bounds_rows(params: TransportParams, wrench):
    """Traction limits of one robot's wrench (F_x, F_y [N], T_z [N m]) as (rows [5], bounds [5]).

    Rows 0-3: the planar force on 4 directions (inscribed octagon of the traction circle, at most
    7.6 % conservative); row 4: the yaw torque. Constraint: -bounds <= rows <= bounds.
    """
    rows = [math.cos(a) * wrench[0] + math.sin(a) * wrench[1] for a in TRACTION_POLYGON_ANGLES]
    rows.append(wrench[2])
    radius = params.traction_force * math.cos(math.pi / 8)
    return ca.vertcat(*rows), [radius] * 4 + [params.yaw_torque_limit]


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
    """CasADi functions of the rigid-contact model with the locomotion layer's saturation.

    ``f(x [12], u [6], p [36]) -> x_dot [12]`` continuous dynamics and
    ``step(x, u, p) -> x_next`` over one interval ``dt`` [s] (``substeps`` RK4 steps).
    """

    def __init__(self, params: TransportParams, dt: float = 0.02, substeps: int = 4):
        self.params = params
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

    def simulate(self, x0, commands, composite: "Composite") -> np.ndarray:
        """Open-loop prediction: states [T+1, 12] for commands [T, 6], each held for dt."""
        p = ca.DM(composite.as_vector())
        states = [np.asarray(x0, dtype=float).ravel()]
        for u in np.asarray(commands, dtype=float):
            states.append(np.asarray(self.step(states[-1], u, p)).ravel())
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
