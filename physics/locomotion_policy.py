"""A learned locomotion policy (``rl.locomotion`` export, ``.npz``) as the legged robot's controller,
and the kernels the training task (:mod:`physics.locomotion`) shares with it.

``EnvConfig(robot="legged", locomotion="<path to policy.npz>")`` replaces the model-based trot
(:func:`physics.legged.trot_controller`) by the policy: the same (vx, vy, wz) command per robot goes
into the policy's observation (:func:`physics.locomotion.locomotion_observation`, clipped to the
command range it was trained on), the MLP runs once per ``decimation`` substeps in Warp kernels (no
torch, so it runs inside the environment step and its CUDA graph), and joint PD
(:func:`physics.locomotion.joint_pd`) tracks its joint targets at every substep. A device-side
counter per robot decides when the MLP runs, so a captured graph replays the same schedule.

The load estimate (:attr:`physics.legged.LeggedRobot.load`, the force-feedback follower's sensor)
comes from the same momentum observer as under the trot, with the feet in contact (foot sphere
within 1 cm of the ground) as the stance legs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import warp as wp

from physics.legged import LEG_JOINTS, hip_position, leg_fk, leg_jacobian, leg_side, momentum_observer

OBS_DIM = 48
"""Observation size of the locomotion task (:mod:`physics.locomotion`) without the error memory."""
MEMORY_DIM = 3
"""Values the velocity-error memory (:func:`error_memory`) appends to the observation when the task's
``error_memory_s`` is positive (``OBS_DIM + MEMORY_DIM`` in all)."""

MEMORY_SCALE = wp.constant(wp.vec3(2.0, 2.0, 1.0))
"""Observation scales of the memory's (vx [m s], vy [m s], wz [rad]) components."""
ACTION_DIM = LEG_JOINTS
LIN_VEL_SCALE, ANG_VEL_SCALE, DOF_VEL_SCALE = 2.0, 0.25, 0.05
"""Observation scales (legged_gym's): base linear velocity, angular velocity, joint velocity."""


SHIPPED_POLICIES = {"learned": Path(__file__).resolve().parent / "assets" / "locomotion_learned.npz"}
"""Learned locomotion policies shipped with the package, by ``EnvConfig.locomotion`` name. ``learned``:
trained from scratch on one NVIDIA H100 in 9.0 min (`studies/legged_gpu.sh locomotion`, 2026-12-22:
6 min with legged_gym's tracking width, 3 min more with the narrow one; 118 M env-steps), the issue-20
targets met on MuJoCo Warp and MuJoCo C (docs/physics.md, "Learned locomotion")."""


def locomotion_policy_path(locomotion: str) -> Path:
    """The policy file of ``EnvConfig.locomotion``: a shipped name (:data:`SHIPPED_POLICIES`) or a path."""
    return SHIPPED_POLICIES.get(locomotion, Path(locomotion))


def observation_size(error_memory_s: float) -> int:
    """Observation size of a policy whose error memory has time constant ``error_memory_s`` [s]:
    ``OBS_DIM``, plus ``MEMORY_DIM`` when it is positive (one rule for the task, export and loading)."""
    return OBS_DIM + (MEMORY_DIM if error_memory_s > 0 else 0)


# ------------------------------------------------------------- kernels shared with the training task
@wp.kernel
def locomotion_observation(
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    trunk_body: wp.array[wp.int32],
    leg_q_start: wp.array[wp.int32],
    leg_dof_start: wp.array[wp.int32],
    commands: wp.array[wp.vec3],
    last_action: wp.array2d[float],
    standing_pose: wp.vec3,
    command_limit: wp.vec3,
    active: wp.array[wp.int32],
    obs: wp.array2d[float],
):
    """obs[robot, 48] (module docstring) from the trunk's pose and velocity (world frame, Newton's
    ``body_q`` / ``body_qd``), the 12 leg joints and the command (vx, vy [m/s], wz [rad/s]), each
    component clipped to +-``command_limit``; only for robots with ``active`` nonzero."""
    r = wp.tid()
    if active[r] == 0:
        return
    b = trunk_body[r]
    rot = wp.transform_get_rotation(body_q[b])
    v = wp.quat_rotate_inv(rot, wp.spatial_top(body_qd[b]))
    w = wp.quat_rotate_inv(rot, wp.spatial_bottom(body_qd[b]))
    g = wp.quat_rotate_inv(rot, wp.vec3(0.0, 0.0, -1.0))
    c = wp.vec3(wp.clamp(commands[r][0], -command_limit[0], command_limit[0]),
                wp.clamp(commands[r][1], -command_limit[1], command_limit[1]),
                wp.clamp(commands[r][2], -command_limit[2], command_limit[2]))
    for k in range(3):
        obs[r, k] = v[k] * LIN_VEL_SCALE
        obs[r, 3 + k] = w[k] * ANG_VEL_SCALE
        obs[r, 6 + k] = g[k]
    obs[r, 9] = c[0] * LIN_VEL_SCALE
    obs[r, 10] = c[1] * LIN_VEL_SCALE
    obs[r, 11] = c[2] * ANG_VEL_SCALE
    qs = leg_q_start[r]
    ds = leg_dof_start[r]
    for j in range(LEG_JOINTS):
        obs[r, 12 + j] = joint_q[qs + j] - standing_pose[j % 3]
        obs[r, 24 + j] = joint_qd[ds + j] * DOF_VEL_SCALE
        obs[r, 36 + j] = last_action[r, j]


@wp.kernel
def joint_pd(
    joint_q: wp.array[float],
    joint_qd: wp.array[float],
    targets: wp.array2d[float],
    leg_q_start: wp.array[wp.int32],
    leg_dof_start: wp.array[wp.int32],
    kp: float,
    kd: float,
    tau_hip: float,
    tau_knee: float,
    torques: wp.array2d[float],
    joint_f: wp.array[float],
):
    """Joint PD toward ``targets`` [rad] for (robot, joint): tau = kp (q* - q) - kd qd [N m], clamped
    to the joint's limit (hip and thigh ``tau_hip``, knee ``tau_knee``); into ``joint_f`` and ``torques``."""
    r, j = wp.tid()
    q = joint_q[leg_q_start[r] + j]
    qd = joint_qd[leg_dof_start[r] + j]
    lim = tau_hip
    if j % 3 == 2:
        lim = tau_knee
    tau = wp.clamp(kp * (targets[r, j] - q) - kd * qd, -lim, lim)
    torques[r, j] = tau
    joint_f[leg_dof_start[r] + j] = tau


@wp.kernel
def error_memory(
    active: wp.array[wp.int32],
    decay: float,
    dt: float,
    update: int,
    memory: wp.array[wp.vec3],
    obs: wp.array2d[float],
):
    """The velocity-error memory of each active robot r: obs[r, 48:51] = ``MEMORY_SCALE`` * m_r, then
    (when ``update``) m_r <- ``decay`` m_r + e_r ``dt``, where e_r = (command - velocity) for vx, vy
    [m/s] and wz [rad/s] as :func:`locomotion_observation` wrote them into obs[r, 0:12] (base frame,
    the command clipped), ``dt`` [s] the policy period and ``decay`` = exp(-dt / tau). m_r is a leaky
    integral of the tracking error (time constant tau [s]): it tells a loaded robot, whose velocity
    lags the command, from an unloaded one; zero after a reset. Each robot reads and writes only its own
    row, so ``obs`` may be the array the observation kernel wrote."""
    r = wp.tid()
    if active[r] == 0:
        return
    m = memory[r]
    for k in range(3):
        obs[r, OBS_DIM + k] = m[k] * MEMORY_SCALE[k]
    if update != 0:
        e = wp.vec3((obs[r, 9] - obs[r, 0]) / LIN_VEL_SCALE, (obs[r, 10] - obs[r, 1]) / LIN_VEL_SCALE,
                    (obs[r, 11] - obs[r, 5]) / ANG_VEL_SCALE)
        memory[r] = m * decay + e * dt


ACTION_CLIP = 100.0
"""Bound on the raw action (legged_gym's clip_actions)."""




@wp.kernel
def policy_tick(counter: wp.array[wp.int32], decimation: int, active: wp.array[wp.int32]):
    """active[r] = 1 when robot r's policy runs this substep (counter multiple of ``decimation``)."""
    r = wp.tid()
    a = int(0)
    if counter[r] % decimation == 0:
        a = 1
    active[r] = a


@wp.kernel
def dense_layer(
    x: wp.array2d[float],
    weight: wp.array2d[float],
    bias: wp.array[float],
    elu: int,
    active: wp.array[wp.int32],
    y: wp.array2d[float],
):
    """y[r, o] = act(sum_i W[o, i] x[r, i] + b[o]) for active robots (ELU when ``elu``, else linear)."""
    r, o = wp.tid()
    if active[r] == 0:
        return
    s = bias[o]
    for i in range(weight.shape[1]):
        s += weight[o, i] * x[r, i]
    if elu != 0 and s < 0.0:
        s = wp.exp(s) - 1.0
    y[r, o] = s


@wp.kernel
def policy_targets(
    actions: wp.array2d[float],
    active: wp.array[wp.int32],
    standing_pose: wp.vec3,
    action_scale: float,
    clip: float,
    targets: wp.array2d[float],
    last_action: wp.array2d[float],
):
    """targets = q0 + action_scale * clip(a) [rad] for active robots; the clipped action is kept as
    ``last_action`` (shared by the training task, where every robot is active)."""
    r, j = wp.tid()
    if active[r] == 0:
        return
    a = wp.clamp(actions[r, j], -clip, clip)
    targets[r, j] = standing_pose[j % 3] + action_scale * a
    last_action[r, j] = a


@wp.kernel
def advance_and_observe_load(
    body_q: wp.array[wp.transform],
    body_qd: wp.array[wp.spatial_vector],
    joint_q: wp.array[float],
    torques: wp.array2d[float],
    trunk_body: wp.array[wp.int32],
    leg_q_start: wp.array[wp.int32],
    l1: float,
    l2: float,
    l3: float,
    hip_x: float,
    hip_y: float,
    contact_height: float,
    mass: float,
    gain: float,
    dt: float,
    counter_in: wp.array[wp.int32],
    momentum_in: wp.array[wp.vec3],
    counter_out: wp.array[wp.int32],
    load_out: wp.array[wp.vec3],
    momentum_out: wp.array[wp.vec3],
):
    """Advance the policy counter; the load observer of :func:`physics.legged.trot_controller` with
    the feet in contact as stance legs: ground force -J^-T tau per contact leg (trunk frame). A foot
    is in contact when its sphere's centre (trunk pose, hip at (+-hip_x, +-hip_y, 0) [m], then
    :func:`physics.legged.leg_fk`) is below ``contact_height`` [m]: only the trunk's body pose is read."""
    r = wp.tid()
    counter_out[r] = counter_in[r] + 1
    b = trunk_body[r]
    X = body_q[b]
    rot = wp.transform_get_rotation(X)
    ground = wp.vec3(0.0)
    for leg in range(4):
        side = leg_side(leg)
        qs = leg_q_start[r] + 3 * leg
        q = wp.vec3(joint_q[qs], joint_q[qs + 1], joint_q[qs + 2])
        foot = wp.transform_point(X, hip_position(leg, hip_x, hip_y) + leg_fk(q, side, l1, l2, l3))
        if foot[2] < contact_height:
            J = leg_jacobian(q, side, l1, l2, l3)
            tau = wp.vec3(torques[r, 3 * leg], torques[r, 3 * leg + 1], torques[r, 3 * leg + 2])
            f = wp.quat_rotate(rot, -(wp.inverse(wp.transpose(J)) * tau))
            ground = ground + wp.vec3(f[0], f[1], 0.0)
    load, momentum = momentum_observer(wp.spatial_top(body_qd[b]), ground, momentum_in[r], mass, gain, dt)
    load_out[r] = load
    momentum_out[r] = momentum


def read_policy(path: Path, name: str, alternatives: str = "") -> tuple[dict, list[tuple[np.ndarray, np.ndarray]]]:
    """(meta, [(w_i, b_i)]) of an exported ``policy.npz`` (:func:`rl.locomotion.export_policy`), checked
    against this build's observation and action sizes; errors name the file as ``name`` and, when it is
    missing, suggest ``alternatives`` before a policy.npz."""
    if not path.is_file():
        raise ValueError(f"{name} {str(path)!r} does not exist; give {alternatives}the path of a policy.npz "
                         "written by colf-mb train-locomotion")
    try:
        data = np.load(path)
        meta = json.loads(str(data["meta"]))
        weights = [(data[f"w{i}"], data[f"b{i}"]) for i in range(meta["layers"])]
    except (OSError, KeyError, ValueError) as error:
        raise ValueError(f"{name} {str(path)!r} is not an exported policy.npz ({error})") from None
    memory_s = meta.get("error_memory_s", 0.0)
    expected = observation_size(memory_s if isinstance(memory_s, (int, float)) else 0.0)
    if meta.get("obs_dim") != expected or meta.get("action_dim") != ACTION_DIM or meta.get("activation") != "elu":
        raise ValueError(f"{name} {str(path)!r} has obs_dim={meta.get('obs_dim')}, action_dim="
                         f"{meta.get('action_dim')}, activation={meta.get('activation')!r}, error_memory_s={memory_s!r}; "
                         f"this build runs obs_dim={OBS_DIM} (error_memory_s 0) or {OBS_DIM + MEMORY_DIM} "
                         f"(error_memory_s > 0), action_dim={ACTION_DIM}, elu")
    if weights[0][0].shape[1] != expected:
        raise ValueError(f"{name} {str(path)!r} declares obs_dim={expected} but its first layer takes "
                         f"{weights[0][0].shape[1]} inputs")
    return meta, weights


class LocomotionPolicy:
    """An exported locomotion policy (``.npz`` from :func:`rl.locomotion.export_policy`) run in Warp."""

    def __init__(self, path: str | Path):
        path = Path(path)
        meta, self.weights = read_policy(path, "locomotion policy", "'trot', 'learned' or ")
        self.path, self.meta = path, meta
        self.action_scale, self.kp, self.kd = float(meta["action_scale"]), float(meta["kp"]), float(meta["kd"])
        self.decimation = int(meta["decimation"])
        self.command_range = tuple(float(c) for c in meta["command_range"])
        self.error_memory_s = float(meta.get("error_memory_s", 0.0))
        """[s] time constant of the velocity-error memory in the policy's observation (0: none)."""
        self.obs_dim = int(meta["obs_dim"])

    def allocate(self, num_robots: int, device: str) -> None:
        self.device = device
        self._w = [(wp.array(w, dtype=float, device=device), wp.array(b, dtype=float, device=device)) for w, b in self.weights]
        self.obs = wp.zeros((num_robots, self.obs_dim), dtype=float, device=device)
        self.memory = wp.zeros(num_robots, dtype=wp.vec3, device=device)
        self.hidden = [wp.zeros((num_robots, w.shape[0]), dtype=float, device=device) for w, _ in self.weights]
        self.targets = wp.zeros((num_robots, ACTION_DIM), dtype=float, device=device)
        self.torques = wp.zeros((num_robots, LEG_JOINTS), dtype=float, device=device)
        self.active = wp.zeros(num_robots, dtype=wp.int32, device=device)
        self.counter = (wp.zeros(num_robots, dtype=wp.int32, device=device), wp.zeros(num_robots, dtype=wp.int32, device=device))
        self.last_action = wp.zeros((num_robots, ACTION_DIM), dtype=float, device=device)

    def check_rate(self, sim_dt: float) -> None:
        """The environment's physics substep must be the policy's (it was trained at that rate)."""
        trained = float(self.meta["sim_dt"])
        if abs(sim_dt - trained) > 1e-9:
            raise ValueError(f"locomotion policy {str(self.path)!r} was trained at a {trained * 1e3:g} ms substep; the "
                             f"environment's is {sim_dt * 1e3:g} ms (EnvConfig.control_hz and substeps); give a matching "
                             "control_hz / substeps")

    def apply(self, robot, state, commands, dt: float, drive) -> None:
        """One substep: maybe run the policy (every ``decimation`` substeps), then joint PD into the
        bound control's ``joint_f``, then the counter and the load observer."""
        p, n = robot.params, commands.shape[0]
        dev = self.device
        _, _, _, _, load, momentum = drive
        counter_in, counter_out = self.counter
        wp.launch(policy_tick, dim=n, device=dev, inputs=[counter_in, self.decimation], outputs=[self.active])
        rng = wp.vec3(*self.command_range)
        wp.launch(locomotion_observation, dim=n, device=dev,
                  inputs=[state.body_q, state.body_qd, state.joint_q, state.joint_qd, robot._trunk, robot._leg_q, robot._leg_dof,
                          commands, self.last_action, wp.vec3(*p.standing_pose), rng, self.active],
                  outputs=[self.obs])
        if self.error_memory_s > 0:
            period = dt * self.decimation
            wp.launch(error_memory, dim=n, device=dev,
                      inputs=[self.active, float(np.exp(-period / self.error_memory_s)), period, 1],
                      outputs=[self.memory, self.obs])
        x = self.obs
        for i, ((w, b), y) in enumerate(zip(self._w, self.hidden)):
            wp.launch(dense_layer, dim=(n, w.shape[0]), device=dev,
                      inputs=[x, w, b, int(i < len(self._w) - 1), self.active], outputs=[y])
            x = y
        wp.launch(policy_targets, dim=(n, ACTION_DIM), device=dev,
                  inputs=[x, self.active, wp.vec3(*p.standing_pose), self.action_scale, ACTION_CLIP],
                  outputs=[self.targets, self.last_action])
        wp.launch(joint_pd, dim=(n, ACTION_DIM), device=dev,
                  inputs=[state.joint_q, state.joint_qd, self.targets, robot._leg_q, robot._leg_dof, self.kp, self.kd,
                          p.torque_limit_hip, p.torque_limit_knee],
                  outputs=[self.torques, robot._control.joint_f])
        wp.launch(advance_and_observe_load, dim=n, device=dev,
                  inputs=[state.body_q, state.body_qd, state.joint_q, self.torques, robot._trunk, robot._leg_q,
                          p.thigh_offset, p.thigh_length, p.calf_length, p.hip_x, p.hip_y, p.foot_radius + 0.01, p.mass,
                          p.load_observer_gain, dt, counter_in, momentum],
                  outputs=[counter_out, load, momentum])
        wp.copy(counter_in, counter_out)

    def reset(self, robot_mask) -> None:
        """Zero the counter (the policy runs at the next substep), last action, targets and error
        memory of the robots in ``robot_mask`` (torch bool [num_robots])."""
        for arr in (self.counter[0], self.counter[1], self.last_action, self.targets, self.memory):
            view = wp.to_torch(arr, requires_grad=False)
            view.masked_fill_(robot_mask.view(-1, *[1] * (view.dim() - 1)).to(view.device), 0)
