"""The ``legged`` robot model: a Go1-class quadruped with 12 actuated joints and its locomotion controller.

The robot is described in ``physics/assets/go1_class.xml`` (MJCF; every number and its public
source in the file's header comment). Newton loads it with ``ModelBuilder.add_mjcf`` and Pinocchio
from the same file (``tests/test_legged_model.py`` checks that their mass matrices and gravity
torques agree). Newton's ``SolverMuJoCo`` simulates it: MuJoCo's C library on the CPU
(``use_mujoco_cpu=True``), MuJoCo Warp on CUDA (see docs/physics.md, "Legged robots").

Locomotion controller (:func:`trot_controller`, one Warp thread per robot, run at every physics
substep): a model-based trot. Diagonal leg pairs alternate (gait frequency ``gait_hz``, duty 0.5);
each foot's target follows from the (vx, vy, wz) command in the robot's heading frame (yaw only):
stance feet move backwards under the body at the commanded foot velocity, swing feet travel on a
raised arc to the Raibert touchdown point (half a stance stride ahead of the nominal foot position
plus ``raibert_gain`` times the velocity error). The targets are expressed in the trunk frame
(so roll and pitch are corrected by the legs), turned into joint angles by closed-form inverse
kinematics, and tracked by joint-space PD with a feed-forward term (J^T f): each stance foot
pushes down with its share of the robot's weight and backwards with its share of a horizontal
stance force (proportional plus integral on the base-frame velocity error: the force that a
sustained load such as a pushed box needs), the vertical shares shifted between front and rear
(left and right) legs so that this force adds no pitch (roll) moment; the target joint velocities
follow from the foot velocity through the leg Jacobian. Torques are clamped to the description's
limits.

SI units throughout: m, kg, s, rad, N, N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import newton
import numpy as np
import warp as wp

from physics.footprint import RobotFootprint
from physics.kernels import shape_command

GO1_MJCF = Path(__file__).parent / "assets" / "go1_class.xml"
"""The robot description (MJCF)."""

GRAVITY = 9.81

LEG_NAMES = ("FR", "FL", "RR", "RL")
"""Leg order in the description (and in the joint coordinates: abduction, hip, knee per leg)."""
JOINTS_PER_LEG = 3
LEG_JOINTS = 12
BODIES_PER_ROBOT = 13
"""Trunk plus 4 x (hip, thigh, calf)."""


@dataclass(frozen=True)
class LeggedRobotParams(RobotFootprint):
    """Constants of the Go1-class robot (geometry and limits as in ``go1_class.xml``) and its
    controller; footprint and command limits: :class:`physics.robots.RobotFootprint`."""

    # --- geometry and limits (go1_class.xml, sources there)
    mass: float = 12.744
    """[kg] total mass of the description (trunk 5.204 kg)."""
    hip_x: float = 0.1881
    """[m] hip joints at (+-hip_x, +-hip_y, 0) in the trunk frame."""
    hip_y: float = 0.04675
    thigh_offset: float = 0.08
    """[m] thigh joint outboard of the hip joint."""
    thigh_length: float = 0.213
    calf_length: float = 0.213
    foot_radius: float = 0.023
    torque_limit_hip: float = 23.7
    """[N m] abduction and hip (thigh) joints."""
    torque_limit_knee: float = 35.55
    abduction_range: tuple[float, float] = (-0.863, 0.863)
    hip_range: tuple[float, float] = (-0.686, 4.501)
    knee_range: tuple[float, float] = (-2.818, -0.888)
    trunk_half_extents: tuple[float, float, float] = (0.19, 0.07, 0.055)
    """[m] the trunk's collision box."""
    hip_radius: float = 0.045
    """[m] the hips' collision spheres."""
    # --- placement
    stance_height: float = 0.29
    """[m] trunk height at which a reset places the robot (legs at the standing pose, feet just touching)."""
    # --- controller
    body_height: float = 0.28
    """[m] trunk height the controller holds (Go1 nominal 0.27-0.30 m)."""
    gait_hz: float = 3.0
    """[Hz] trot frequency (period 0.33 s, 0.17 s stance per leg). 2.5 Hz tracked as well but tipped
    under combined commands (backward and sideways) and pushed the box less far (mean 0.67 m
    against 0.71 m in 3 s, 16 environments)."""
    swing_height: float = 0.05
    """[m] swing foot apex above the ground."""
    raibert_gain: float = 0.08
    """[s] touchdown shift per m/s of velocity error (Raibert heuristic; about sqrt(h/g)/2)."""
    kp: float = 60.0
    """[N m/rad] joint position gain."""
    kd: float = 1.5
    """[N m s/rad] joint velocity gain (explicit at dt = 5 ms: kd dt / I_joint < 1 with I about 0.016 kg m^2)."""
    command_tau: float = 0.15
    """[s] first-order filter of the velocity command (no step change of the foot targets)."""
    accel_limit: float = 2.0
    """[m/s^2] bound on the filtered command's change in vx and vy per second: a command that jumps
    between the limits every control step (as policies trained on ``base`` give) becomes a ramp the
    trot can follow; without it such commands tipped the robots within 1-7 s (1 m/s sideways
    bang-bang: 7 of 8 robot pairs fell in 10 s; with the bound none)."""
    yaw_accel_limit: float = 4.0
    """[rad/s^2] the same bound on the yaw-rate command."""
    envelope: tuple[float, float, float] = (0.8, 0.3, 0.8)
    """[m/s, m/s, rad/s] the trot's command envelope: a command (vx, vy, wz) with
    (vx / e0)^2 + (vy / e1)^2 + (wz / e2)^2 > 1 is scaled onto that ellipsoid before the filter,
    as a locomotion controller saturates what its gait cannot hold. Measured on the CPU, 2026-12-17:
    constant commands held 4 s from standing on a 75-point grid over [-1, 1]^3 tipped 38 of 75
    robot pairs without it (2.5 Hz; sideways 1 m/s among them) and none with it; random corner
    commands of [-1, 1]^3 held 0.2 s or 1 s tipped 8 of 8 pairs within 10 s without it, none with it.
    The tracking targets (0.5 m/s forward, 0.3 m/s sideways, 0.8 rad/s) lie inside it."""
    stand_speed: float = 0.02
    vel_ff: float = 1.0
    integral_gain: float = 1.5
    """[1/s] integral gain on the velocity error (vx, vy [m/s], wz [rad/s]) added to the foot velocities."""
    integral_limit: float = 0.4
    """[m/s] (rad/s) bound of that integral."""
    """[-] weight of the target joint velocities from the foot velocity (0: damp towards rest)."""
    """[m/s] (and rad/s) below this command the robot stands on four feet instead of trotting."""
    force_gain: float = 2.0
    """[1/s] stance force feed-forward: horizontal force mass * force_gain * (velocity error) [N]
    (base-frame vx, vy), shared by the stance feet through J^T (the force to push with)."""
    force_integral_gain: float = 50.0
    """[1/s^2] integral of that force: mass * force_integral_gain * (velocity error) per second
    [N/s]; holds the force a sustained load (a box's friction) needs at zero velocity error."""
    force_limit: float = 1.0
    """[-] bound of the horizontal stance force as a fraction of the robot's weight. Above the feet's
    friction (0.8): what the feet can transmit is left to the contacts, so a load larger than the
    legs can hold slides the feet (or tips the robot), as physics decides."""
    load_observer_gain: float = 10.0
    """[1/s] bandwidth of the load observer (:attr:`LeggedRobot.load`): a momentum observer on the
    robot's horizontal momentum (mass x trunk velocity) driven by the stance feet's ground forces,
    which follow from the joint torques (f = -J^-T tau per stance leg)."""
    load_shift: float = 1.0
    """[-] weight of the front/rear (left/right) vertical load shift that balances the stance force's
    pitch (roll) moment (1: the full moment of the force at the feet, body_height below the trunk)."""
    standing_pose: tuple[float, float, float] = (0.0, 0.9, -1.8)
    """[rad] abduction, hip, knee of every leg at reset (menagerie's 'home' keyframe)."""

    head_front: float = 0.275
    """[m] front of the head's collision box (at x = 0.25 m, half-length 0.025 m, on the trunk body)."""

    @property
    def contact_reach(self) -> float:
        """[m] the furthest front of the trunk body's shapes and the hip spheres (the head, 0.275 m):
        only those shapes flag box contact and latch (the legs are not flagged)."""
        return max(self.trunk_half_extents[0], self.hip_x + self.hip_radius, self.head_front)


# ---------------------------------------------------------------------------------- leg kinematics
@wp.func
def leg_front(leg: int) -> float:
    """+1 for a front leg, -1 for a rear one (legs in the order FR, FL, RR, RL)."""
    if leg >= 2:
        return -1.0
    return 1.0


@wp.func
def leg_side(leg: int) -> float:
    """+1 for a left leg, -1 for a right one (legs in the order FR, FL, RR, RL)."""
    if leg == 0 or leg == 2:
        return -1.0
    return 1.0


@wp.func
def hip_position(leg: int, hip_x: float, hip_y: float) -> wp.vec3:
    """The hip joint of ``leg`` in the trunk frame [m]: (+-hip_x, +-hip_y, 0)."""
    return wp.vec3(leg_front(leg) * hip_x, leg_side(leg) * hip_y, 0.0)


@wp.func
def leg_fk(q: wp.vec3, side: float, l1: float, l2: float, l3: float) -> wp.vec3:
    """Foot-sphere centre [m] relative to the abduction joint, trunk frame, for joint angles q
    (abduction about x, hip and knee about y); ``side`` +1 for a left leg, -1 for a right one."""
    x = -l2 * wp.sin(q[1]) - l3 * wp.sin(q[1] + q[2])
    y = side * l1
    z = -l2 * wp.cos(q[1]) - l3 * wp.cos(q[1] + q[2])
    c = wp.cos(q[0])
    s = wp.sin(q[0])
    return wp.vec3(x, y * c - z * s, y * s + z * c)


@wp.func
def leg_ik(p: wp.vec3, side: float, l1: float, l2: float, l3: float) -> wp.vec3:
    """Joint angles [rad] (knee bent backwards, knee < 0) that put the foot at ``p`` (see ``leg_fk``);
    an unreachable target gives the nearest reachable pose along the same direction."""
    d2 = p[1] * p[1] + p[2] * p[2]
    zl = -wp.sqrt(wp.max(d2 - l1 * l1, 1.0e-6))
    q0 = wp.atan2(p[2], p[1]) - wp.atan2(zl, side * l1)
    if q0 > wp.pi:
        q0 = q0 - 2.0 * wp.pi
    if q0 < -wp.pi:
        q0 = q0 + 2.0 * wp.pi
    x = p[0]
    r2 = x * x + zl * zl
    c2 = wp.clamp((r2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3), -1.0, 0.99)
    q2 = -wp.acos(c2)
    q1 = wp.atan2(-x, -zl) - wp.atan2(l3 * wp.sin(q2), l2 + l3 * wp.cos(q2))
    return wp.vec3(q0, q1, q2)


@wp.func
def leg_jacobian(q: wp.vec3, side: float, l1: float, l2: float, l3: float) -> wp.mat33:
    """d(foot position)/dq [m/rad] of ``leg_fk`` (central differences, 1e-4 rad)."""
    h = 1.0e-4
    cols = wp.mat33()
    for k in range(3):
        dq = wp.vec3(0.0)
        dq[k] = h
        d = (leg_fk(q + dq, side, l1, l2, l3) - leg_fk(q - dq, side, l1, l2, l3)) / (2.0 * h)
        cols[0, k] = d[0]
        cols[1, k] = d[1]
        cols[2, k] = d[2]
    return cols


@wp.struct
class TrotParams:
    hip_x: float
    hip_y: float
    l1: float
    l2: float
    l3: float
    foot_radius: float
    body_height: float
    gait_hz: float
    swing_height: float
    raibert_gain: float
    kp: float
    kd: float
    command_tau: float
    accel_limit: float
    yaw_accel_limit: float
    envelope: wp.vec3
    stand_speed: float
    vel_ff: float
    integral_gain: float
    integral_limit: float
    force_gain: float
    force_integral_gain: float
    force_limit: float
    load_shift: float
    load_observer_gain: float
    mass: float
    weight: float
    tau_hip: float
    tau_knee: float
    q_lo: wp.vec3
    q_hi: wp.vec3


@wp.func
def yaw_quat(q: wp.quat) -> wp.quat:
    yaw = wp.atan2(2.0 * (q[3] * q[2] + q[0] * q[1]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))
    return wp.quat(0.0, 0.0, wp.sin(0.5 * yaw), wp.cos(0.5 * yaw))


@wp.func
def momentum_observer(v_world: wp.vec3, ground: wp.vec3, momentum_in: wp.vec3, mass: float, gain: float, dt: float):
    """Horizontal load estimate of a momentum observer: l = K (M v - p) with dp/dt = G + l, where v is
    the trunk velocity [m/s] (world frame, only x, y used), G the ground force on the robot [N] (world
    frame, horizontal) and p the integral ``momentum_in`` [N s]. Returns l and p after ``dt``."""
    momentum = wp.vec3(v_world[0], v_world[1], 0.0) * mass
    load = (momentum - momentum_in) * gain
    return load, momentum_in + (ground + load) * dt


@wp.kernel
def trot_controller(
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    commands: wp.array[wp.vec3],
    trunk_body: wp.array[wp.int32],
    leg_q_start: wp.array[wp.int32],
    leg_dof_start: wp.array[wp.int32],
    p: TrotParams,
    dt: float,
    phase_in: wp.array[float],
    command_in: wp.array[wp.vec3],
    integral_in: wp.array[wp.vec3],
    force_in: wp.array[wp.vec3],
    momentum_in: wp.array[wp.vec3],
    joint_f: wp.array[float],
    phase_out: wp.array[float],
    command_out: wp.array[wp.vec3],
    integral_out: wp.array[wp.vec3],
    force_out: wp.array[wp.vec3],
    load_out: wp.array[wp.vec3],
    momentum_out: wp.array[wp.vec3],
):
    """One substep (``dt`` [s]) of the trot controller for robot ``tid``: writes the 12 leg joint
    torques [N m] into ``joint_f``; advances the gait phase [cycles] and the filtered command."""
    tid = wp.tid()
    X = body_q[trunk_body[tid]]
    rot = wp.transform_get_rotation(X)
    q_yaw = yaw_quat(rot)
    q_rp = wp.mul(wp.quat_inverse(q_yaw), rot)  # roll/pitch part: trunk frame -> heading frame
    v_world = wp.spatial_top(body_qd[trunk_body[tid]])
    w_world = wp.spatial_bottom(body_qd[trunk_body[tid]])
    v_h = wp.quat_rotate_inv(q_yaw, v_world)

    cmd = shape_command(commands[tid], command_in[tid], p.envelope, p.command_tau, p.accel_limit, p.yaw_accel_limit, dt)
    command_out[tid] = cmd
    # integral of the velocity error (base frame vx, vy; wz): the foot velocities absorb slip and scuffing
    err = wp.vec3(cmd[0] - v_h[0], cmd[1] - v_h[1], cmd[2] - w_world[2])
    integ = integral_in[tid] + err * (p.integral_gain * dt)
    for k in range(3):
        integ[k] = wp.clamp(integ[k], -p.integral_limit, p.integral_limit)
    integral_out[tid] = integ
    drive = cmd + integ
    moving = wp.abs(cmd[0]) > p.stand_speed or wp.abs(cmd[1]) > p.stand_speed or wp.abs(cmd[2]) > p.stand_speed
    phase = phase_in[tid]
    # stand (phase held at a touchdown) when the command is ~0; trot otherwise
    if moving or phase > 0.0:
        phase = phase + dt * p.gait_hz
        if phase >= 1.0:
            phase = phase - 1.0
            if not moving:
                phase = 0.0
    phase_out[tid] = phase
    standing = not moving and phase == 0.0
    # stance force [N] (heading frame x, y): proportional plus integral on the velocity error, bounded
    f_max = p.force_limit * p.weight
    f_int = force_in[tid] + wp.vec3(err[0], err[1], 0.0) * (p.mass * p.force_integral_gain * dt)
    if wp.length(f_int) > f_max:
        f_int = f_int * (f_max / wp.length(f_int))
    if not moving:
        integral_out[tid] = wp.vec3(0.0)
        drive = cmd
        f_int = wp.vec3(0.0)
    force_out[tid] = f_int
    f_push = f_int
    if moving:
        f_push = f_int + wp.vec3(err[0], err[1], 0.0) * (p.mass * p.force_gain)
    if wp.length(f_push) > f_max:
        f_push = f_push * (f_max / wp.length(f_push))
    t_stance = 0.5 / p.gait_hz
    t_swing = 0.5 / p.gait_hz
    n_stance = 2.0
    if standing:
        n_stance = 4.0
    ground = wp.vec3(0.0)  # horizontal ground force on the robot [N], heading frame, from the stance legs' torques

    for leg in range(4):
        sx = leg_front(leg)
        side = leg_side(leg)
        hip = hip_position(leg, p.hip_x, p.hip_y)
        nom = wp.vec2(hip[0], hip[1] + side * p.l1)
        v_leg = wp.vec2(drive[0] - drive[2] * nom[1], drive[1] + drive[2] * nom[0])
        v_act = wp.vec2(v_h[0] - w_world[2] * nom[1], v_h[1] + w_world[2] * nom[0])
        # FR and RL in phase, FL and RR half a cycle later
        lp = phase
        if leg == 1 or leg == 2:
            lp = phase + 0.5
            if lp >= 1.0:
                lp = lp - 1.0
        off = wp.vec2(0.0)
        dz = float(0.0)
        v_foot = wp.vec3(0.0)  # foot velocity relative to the trunk, heading frame
        stance = standing or lp < 0.5
        if stance:
            s = lp / 0.5
            if standing:
                s = 0.5
            off = v_leg * t_stance * (0.5 - s)
            v_foot = wp.vec3(-v_leg[0], -v_leg[1], 0.0)
        else:
            s = (lp - 0.5) / 0.5
            start = -v_leg * (0.5 * t_stance)
            end = v_leg * (0.5 * t_stance) + (v_act - v_leg) * p.raibert_gain
            blend = 0.5 * (1.0 - wp.cos(wp.pi * s))
            off = start + (end - start) * blend
            dz = p.swing_height * wp.sin(wp.pi * s)
            rate = 0.5 * wp.pi * wp.sin(wp.pi * s) / t_swing
            v_foot = wp.vec3((end[0] - start[0]) * rate, (end[1] - start[1]) * rate,
                             p.swing_height * wp.pi * wp.cos(wp.pi * s) / t_swing)
        target_h = wp.vec3(nom[0] + off[0], nom[1] + off[1], -(p.body_height - p.foot_radius) + dz)
        target_b = target_h - hip  # trunk frame: stance legs hold the trunk parallel to the ground (the targets do not depend on roll and pitch)
        q_des = leg_ik(target_b, side, p.l1, p.l2, p.l3)
        for k in range(3):
            q_des[k] = wp.clamp(q_des[k], p.q_lo[k], p.q_hi[k])
        qs = leg_q_start[tid] + 3 * leg
        ds = leg_dof_start[tid] + 3 * leg
        q = wp.vec3(joint_q[qs], joint_q[qs + 1], joint_q[qs + 2])
        qd = wp.vec3(joint_qd[ds], joint_qd[ds + 1], joint_qd[ds + 2])
        J = leg_jacobian(q, side, p.l1, p.l2, p.l3)
        qd_des = wp.inverse(J) * v_foot * p.vel_ff
        tau = p.kp * (q_des - q) + p.kd * (qd_des - qd)
        if stance:
            # each stance foot pushes down with its weight share and backwards with its share of the
            # stance force; the vertical shares shift between front and rear (left and right) legs so
            # that the horizontal force at the feet, body_height below the trunk, adds no pitch (roll)
            arm_x = p.hip_x
            arm_y = p.hip_y + p.l1
            fz = p.weight / n_stance - p.load_shift * sx * p.body_height * f_push[0] / (n_stance * arm_x) \
                - p.load_shift * side * p.body_height * f_push[1] / (n_stance * arm_y)
            f_env = wp.quat_rotate_inv(q_rp, wp.vec3(-f_push[0] / n_stance, -f_push[1] / n_stance, -wp.max(fz, 0.0)))
            tau = tau + wp.transpose(J) * f_env
        limits = wp.vec3(p.tau_hip, p.tau_hip, p.tau_knee)
        for k in range(3):
            tau[k] = wp.clamp(tau[k], -limits[k], limits[k])
            joint_f[ds + k] = tau[k]
        if stance:
            # the foot pushes the ground with J^-T tau (trunk frame); the ground pushes back
            f_ground = wp.quat_rotate(q_rp, -(wp.inverse(wp.transpose(J)) * tau))
            ground = ground + wp.vec3(f_ground[0], f_ground[1], 0.0)
    # load observer (world frame, horizontal): M dv/dt = ground + load; the momentum observer
    # r = K (M v - integral of (ground + r)) needs no differentiated velocity
    load, momentum = momentum_observer(v_world, wp.quat_rotate(q_yaw, ground), momentum_in[tid], p.mass,
                                       p.load_observer_gain, dt)
    momentum_out[tid] = momentum
    load_out[tid] = load


def trot_params(p: LeggedRobotParams) -> TrotParams:
    t = TrotParams()
    t.hip_x, t.hip_y, t.l1, t.l2, t.l3 = p.hip_x, p.hip_y, p.thigh_offset, p.thigh_length, p.calf_length
    t.foot_radius, t.body_height, t.gait_hz, t.swing_height = p.foot_radius, p.body_height, p.gait_hz, p.swing_height
    t.raibert_gain, t.kp, t.kd, t.command_tau, t.stand_speed = p.raibert_gain, p.kp, p.kd, p.command_tau, p.stand_speed
    t.accel_limit, t.yaw_accel_limit = p.accel_limit, p.yaw_accel_limit
    t.envelope = wp.vec3(*p.envelope)
    t.weight = p.mass * GRAVITY
    t.vel_ff = p.vel_ff
    t.integral_gain, t.integral_limit = p.integral_gain, p.integral_limit
    t.force_gain, t.force_integral_gain, t.force_limit, t.mass = p.force_gain, p.force_integral_gain, p.force_limit, p.mass
    t.load_shift = p.load_shift
    t.load_observer_gain = p.load_observer_gain
    t.tau_hip, t.tau_knee = p.torque_limit_hip, p.torque_limit_knee
    t.q_lo = wp.vec3(p.abduction_range[0], p.hip_range[0], p.knee_range[0])
    t.q_hi = wp.vec3(p.abduction_range[1], p.hip_range[1], p.knee_range[1])
    return t


# ---------------------------------------------------------------------------------- scene
TILE_SPACING = 40.0
"""[m] distance between neighbouring environments' origins when all environments share one MuJoCo
world (the CPU path: MuJoCo's C library simulates one world; Newton's separate worlds would
simulate only the first). Bodies of an environment stay within +-20 m of its origin."""


@dataclass(frozen=True)
class LeggedLayout:
    """Indices of the legged scene's entities (per world: box, robot 0's 13 bodies, robot 1's, landmarks)."""

    num_envs: int
    num_landmarks: int
    bodies_per_world: int
    joints_coords_per_world: int
    dofs_per_world: int
    shapes_per_world: int
    trunk_local: tuple[int, int]
    """Local body index of each robot's trunk."""
    offsets: np.ndarray
    """[N, 2] world-frame origin [m] of each environment (zero with one Newton world per environment)."""


def env_offsets(num_envs: int, tiled: bool) -> np.ndarray:
    """[N, 2] origin [m] of each environment: a square grid TILE_SPACING apart (tiled) or zeros."""
    if not tiled:
        return np.zeros((num_envs, 2), dtype=np.float32)
    cols = int(math.ceil(math.sqrt(num_envs)))
    i = np.arange(num_envs)
    return np.stack([(i % cols) * TILE_SPACING, (i // cols) * TILE_SPACING], -1).astype(np.float32)


@wp.kernel
def gather_task_bodies(
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    slot_body: wp.array[wp.int32],
    slot_offset: wp.array[wp.vec3],
    task_q: wp.array[wp.transform],
    task_qd: wp.array[wp.spatial_vector],
):
    """Copy the task-level bodies (per environment: box, trunk 0, trunk 1, landmarks) out of the full
    state, in each environment's own frame (its origin ``slot_offset`` [m] subtracted)."""
    k = wp.tid()
    X = body_q[slot_body[k]]
    task_q[k] = wp.transform(wp.transform_get_translation(X) - slot_offset[k], wp.transform_get_rotation(X))
    task_qd[k] = body_qd[slot_body[k]]


@wp.kernel
def root_bodies_from_joints(
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    slot_body: wp.array[wp.int32],
    slot_q_start: wp.array[wp.int32],
    slot_dof_start: wp.array[wp.int32],
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
):
    """Pose and velocity of the task-level bodies (free roots: box, trunks, landmarks) from their free
    joints' coordinates: pose of the body origin; velocity (COM linear [m/s], angular [rad/s]), world
    frame; Newton's forward kinematics gives the same for a root whose joint frames are the identity
    (as :func:`scatter_task_bodies` writes them). The legs' bodies are left as they were."""
    k = wp.tid()
    qs = slot_q_start[k]
    ds = slot_dof_start[k]
    b = slot_body[k]
    body_q[b] = wp.transform(wp.vec3(joint_q[qs], joint_q[qs + 1], joint_q[qs + 2]),
                             wp.quat(joint_q[qs + 3], joint_q[qs + 4], joint_q[qs + 5], joint_q[qs + 6]))
    body_qd[b] = wp.spatial_vector(joint_qd[ds], joint_qd[ds + 1], joint_qd[ds + 2],
                                   joint_qd[ds + 3], joint_qd[ds + 4], joint_qd[ds + 5])


@wp.kernel
def articulation_mask_from_envs(
    env_mask: wp.array[wp.bool],
    articulation_env: wp.array[wp.int32],
    articulation_mask: wp.array[wp.bool],
):
    """articulation_mask[a] = env_mask[environment of articulation a]."""
    a = wp.tid()
    articulation_mask[a] = env_mask[articulation_env[a]]


@wp.kernel
def scatter_task_bodies(
    task_q: wp.array[wp.transform],
    task_qd: wp.array[wp.spatial_vector],
    slot_body: wp.array[wp.int32],
    slot_offset: wp.array[wp.vec3],
    slot_q_start: wp.array[wp.int32],
    slot_dof_start: wp.array[wp.int32],
    env_mask: wp.array[wp.bool],
    slots_per_env: int,
    standing_pose: wp.vec3,
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
):
    """Write the task-level bodies back into the full state: the free joints' coordinates (pose of the
    body origin; velocity (COM linear, angular), world frame, Newton's convention) and the bodies.
    For the environments in ``env_mask`` also put both robots' legs at ``standing_pose`` [rad] at rest
    (a reset); slots 1 and 2 of each environment are the trunks, whose 12 leg coordinates follow."""
    k = wp.tid()
    X = task_q[k]
    X = wp.transform(wp.transform_get_translation(X) + slot_offset[k], wp.transform_get_rotation(X))
    v = task_qd[k]
    b = slot_body[k]
    body_q[b] = X
    body_qd[b] = v
    qs = slot_q_start[k]
    ds = slot_dof_start[k]
    for i in range(7):
        joint_q[qs + i] = X[i]
    for i in range(6):
        joint_qd[ds + i] = v[i]
    local = k % slots_per_env
    if (local == 1 or local == 2) and env_mask[k / slots_per_env]:
        for j in range(LEG_JOINTS):
            joint_q[qs + 7 + j] = standing_pose[j % 3]
            joint_qd[ds + 6 + j] = 0.0


@wp.kernel
def ground_touch(
    body_q: wp.array[wp.transform],
    trunk_body: wp.array[wp.int32],
    trunk_half: wp.vec3,
    hip_radius: float,
    tolerance: float,
    downed: wp.array[wp.int32],
):
    """downed[robot] = 1 when the trunk box's lowest corner or a hip sphere's lowest point is within
    ``tolerance`` [m] of the ground plane z = 0 (a fall); 0 otherwise."""
    r = wp.tid()
    b = trunk_body[r]
    X = body_q[b]
    low = float(1.0e6)
    for c in range(8):
        sx = float(1.0)
        sy = float(1.0)
        sz = float(1.0)
        if c % 2 == 1:
            sx = -1.0
        if (c / 2) % 2 == 1:
            sy = -1.0
        if c >= 4:
            sz = -1.0
        p = wp.transform_point(X, wp.vec3(sx * trunk_half[0], sy * trunk_half[1], sz * trunk_half[2]))
        low = wp.min(low, p[2])
    for leg in range(4):
        low = wp.min(low, wp.transform_get_translation(body_q[b + 1 + 3 * leg])[2] - hip_radius)
    hit = int(0)
    if low < tolerance:
        hit = 1
    downed[r] = hit


class LeggedRobot:
    """The ``legged`` robot model (``EnvConfig(robot="legged")``): the Go1-class description and its
    trot controller. It follows :class:`physics.robots.RobotModel`; the environment that uses it is
    :class:`physics.legged_env.LeggedTransportEnv` (its own scene and solver)."""

    name = "legged"
    bodies_per_robot = BODIES_PER_ROBOT

    def __init__(self, params: LeggedRobotParams | None = None, policy=None):
        self.params = params or LeggedRobotParams()
        self._trot = trot_params(self.params)
        self.policy = policy
        """None: the trot; else a learned policy (:class:`physics.locomotion_policy.LocomotionPolicy`,
        ``EnvConfig.locomotion``) that replaces it."""

    def add_to_builder(self, builder: newton.ModelBuilder, x: float, y: float, label: str, shape_cfg=None) -> int:
        """Add the description at (x, y) [m]; return the trunk's body index. Its shapes are labelled
        ``<label>/<geom>`` (``robot0/trunk``, ``robot0/FR_foot``, ...): one object per robot."""
        first, first_shape = builder.body_count, builder.shape_count
        builder.add_mjcf(str(GO1_MJCF), xform=wp.transform((x, y, 0.0), wp.quat_identity()), enable_self_collisions=False)
        if builder.body_count - first != BODIES_PER_ROBOT:
            raise RuntimeError(f"{GO1_MJCF.name} gave {builder.body_count - first} bodies, expected {BODIES_PER_ROBOT}")
        for s in range(first_shape, builder.shape_count):
            builder.shape_label[s] = f"{label}/{builder.shape_label[s].rsplit('/', 1)[-1]}"
        return first

    def bind(self, control: newton.Control, trunk_body: wp.array, leg_q_start: wp.array, leg_dof_start: wp.array) -> None:
        """Where the controller reads and writes: trunk body, first leg coordinate and first leg dof per robot [N*2]."""
        self._control, self._trunk, self._leg_q, self._leg_dof = control, trunk_body, leg_q_start, leg_dof_start

    def allocate(self, num_robots: int, device: str) -> None:
        self.drive = self.new_drive_state(num_robots, device)
        self._drive_views = [wp.to_torch(a, requires_grad=False) for a in self.drive]
        if self.policy is not None:
            self.policy.allocate(num_robots, device)

    def new_drive_state(self, num_robots: int, device: str, requires_grad: bool = False) -> tuple[wp.array, ...]:
        """Gait phase [cycles] (float), filtered command (vec3), velocity-error integral (vec3), the
        stance force's integral [N] (vec3, heading frame x, y), the load estimate (:attr:`load`) and
        the load observer's momentum integral [N s] (vec3, world frame), [num_robots] each."""
        return (wp.zeros(num_robots, dtype=float, device=device),
                *(wp.zeros(num_robots, dtype=wp.vec3, device=device) for _ in range(5)))

    @property
    def load(self) -> wp.array:
        """The load estimate (fx, fy [N] world frame, tz = 0), vec3 [num_robots]: the horizontal force
        that something other than the ground (the box, the other robot) exerts on the robot, from a
        momentum observer (``load_observer_gain``): the robot's mass times its trunk velocity against
        the integral of the stance feet's ground forces, which follow from the joint torques the trot
        writes (f = -J^-T tau per stance leg, in the gait's schedule; legs' own inertia neglected).
        The force-feedback follower's sensor. No yaw-torque estimate (tz is 0)."""
        return self.drive[4]

    def reset(self, robot_mask) -> None:
        for view in self._drive_views:
            view.masked_fill_(robot_mask.view(-1, *[1] * (view.dim() - 1)), 0.0)
        if self.policy is not None:
            self.policy.reset(robot_mask)

    def apply_commands(self, model, state, commands, robot_body, fall_tilt, dt, drive_in=None, drive_out=None) -> None:
        """Write the leg torques [N m] for ``commands`` [N*2] (vec3: vx, vy [m/s] base frame, wz [rad/s])
        into the bound control's ``joint_f``; advance the controller state by ``dt`` [s]."""
        if self.policy is not None:
            self.policy.apply(self, state, commands, dt, self.drive)
            return
        phase, command, integral, force, _, momentum = self.drive if drive_in is None else drive_in
        out = self.drive if drive_out is None else drive_out
        wp.launch(
            trot_controller, dim=commands.shape[0],
            inputs=[state.body_q, state.body_qd, state.joint_q, state.joint_qd, commands, self._trunk, self._leg_q,
                    self._leg_dof, self._trot, dt, phase, command, integral, force, momentum],
            outputs=[self._control.joint_f, *out],
            device=model.device,
        )
