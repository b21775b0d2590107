"""Learned locomotion for the ``legged`` robot: the velocity-tracking task and its shared kernels.

The task follows legged_gym / Isaac Lab's flat-ground velocity tracking (Rudin et al. 2022,
"Learning to walk in minutes using massively parallel deep RL"): one Go1-class robot
(:mod:`physics.legged`, ``go1_class.xml``) per environment on flat ground, no box.

- **Command** (vx, vy [m/s] base frame, wz [rad/s]): uniform in +-``command_range``, a zero command
  with probability ``zero_command_prob``, else a turn in place (vx = vy = 0, wz unchanged) with
  probability ``turn_prob``; resampled every ``command_resample_s``.
- **Observation** (``OBS_DIM`` = 48, kernel :func:`physics.locomotion_policy.locomotion_observation`,
  shared with the deployed controller): base-frame linear velocity x 2, base-frame angular velocity x 0.25, gravity
  in the base frame, command x (2, 2, 0.25), joint positions minus the standing pose, joint
  velocities x 0.05, last action; with ``error_memory_s`` > 0, three more values
  (:func:`physics.locomotion_policy.error_memory`): a leaky integral of the velocity error (command
  minus velocity: vx, vy, wz) with that time constant, the memory a memoryless policy lacks to tell a
  loaded robot from an unloaded one.
- **Action** (:data:`ACTION_DIM` = 12) at 1 / (``decimation`` ``sim_dt``) = 50 Hz: joint position
  targets q0 + ``action_scale`` a, tracked by joint PD (``kp``, ``kd``) at every physics substep
  (kernel :func:`physics.locomotion_policy.joint_pd`), torques clamped to the description's limits.
- **Reward** per step (:meth:`LocomotionTask.reward_terms`, weights in :class:`LocomotionTaskConfig`,
  each times the control period, the sum clipped at 0 from below as legged_gym's
  ``only_positive_rewards``): velocity tracking exp(-err^2 / 0.25), penalties on vertical velocity,
  roll/pitch rate, torques, joint accelerations, action rate and tilt, and a foot air-time bonus.
- **Terminations**: tilt beyond ``fall_tilt_rad`` or the trunk below ``min_height`` (a fall);
  time-outs after ``episode_length_s`` are truncations.
- **Randomisation**: foot friction per robot (``friction_range``), a payload on the trunk
  (``payload_range``), both drawn once per robot at construction, before the solver is built;
  and pushes: every ``push_interval_s`` the trunk's horizontal velocity jumps by up to
  ``push_speed``; and a horizontal load (a box's friction, as in pushing): with probability
  ``load_prob`` per command, a force of magnitude uniform in ``load_range`` on the trunk's centre of
  mass, horizontal and against the commanded planar velocity (world frame, from the trunk's heading
  at each policy step; none for a planar command under 0.1 m/s). It is not observed; the error
  memory, when on, is the policy's only trace of it.

Scene and solver as :class:`physics.legged_env.LeggedTransportEnv`: Newton's ``SolverMuJoCo``, MuJoCo's
C library on the CPU (all robots in one MuJoCo world, ``physics.legged.TILE_SPACING`` apart), MuJoCo
Warp on CUDA (one world per robot). Batched torch tensors on the task's device throughout.

SI units: m, kg, s, rad, N, N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import newton
import numpy as np
import torch
import warp as wp

from physics import legged
from physics.config import MUJOCO_BACKENDS, EnvConfig, check_choice
from physics.legged import BODIES_PER_ROBOT, LEG_JOINTS, LeggedRobot, LeggedRobotParams
from physics.locomotion_policy import (ACTION_CLIP, ACTION_DIM, MEMORY_DIM, error_memory, joint_pd,
                                       locomotion_observation, observation_size, policy_targets)
from physics.observations import yaw_from_quat

Q_PER_ROBOT, DOF_PER_ROBOT = 7 + LEG_JOINTS, 6 + LEG_JOINTS


def _rand(generator: torch.Generator, shape, device) -> torch.Tensor:
    """Uniform [0, 1) draws of ``shape`` from a CPU ``generator``, moved to ``device``: a seeded task
    draws the same numbers on CUDA as on the CPU."""
    return torch.rand(shape, generator=generator).to(device)


@dataclass(frozen=True)
class LocomotionTaskConfig:
    """The locomotion task (module docstring). Reward weights are legged_gym's flat-ground values for
    Go1 where it has them."""

    num_envs: int = 128
    """Robots (one per environment)."""
    device: str = "cpu"
    mujoco: str = "auto"
    """``auto`` (MuJoCo C on the CPU, MuJoCo Warp on CUDA), ``c`` or ``warp``."""
    seed: int = 0
    sim_dt: float = 0.005
    """[s] physics substep."""
    decimation: int = 4
    """Substeps per policy step (50 Hz at 5 ms)."""
    episode_length_s: float = 20.0
    command_resample_s: float = 10.0
    command_range: tuple[float, float, float] = (1.0, 0.5, 1.0)
    """[m/s, m/s, rad/s] commands are uniform in +-these (covers the tracking targets 0.5 forward, 0.3
    sideways, 0.8 rad/s)."""
    zero_command_prob: float = 0.1
    turn_prob: float = 0.0
    """Probability per non-zero command that it turns in place: vx = vy = 0, wz kept (uniform commands
    almost never ask for that: a planar command under 0.1 m/s comes 1.6 % of the time; 0: legged_gym's
    sampling, no extra draws)."""
    action_scale: float = 0.25
    """[rad] joint target offset per unit action."""
    kp: float = 20.0
    """[N m/rad] joint PD stiffness (legged_gym's Go1)."""
    kd: float = 0.5
    """[N m s/rad] joint PD damping."""
    friction_range: tuple[float, float] = (0.5, 1.25)
    """Foot friction per robot (MuJoCo takes the larger of a pair; the ground is set to the lower bound)."""
    payload_range: tuple[float, float] = (-1.0, 3.0)
    """[kg] mass added to the trunk per robot."""
    reset_joint_scale: tuple[float, float] = (0.5, 1.5)
    """Reset joint angles: the standing pose times a factor uniform in this range per joint (legged_gym's)."""
    reset_speed: float = 0.5
    """[m/s, rad/s] reset trunk velocity (linear and angular, each component) uniform in +-this (legged_gym's)."""
    push_interval_s: float = 8.0
    push_speed: float = 0.5
    """[m/s] bound of each horizontal velocity jump."""
    load_prob: float = 0.0
    """Probability per command that the trunk carries a horizontal load against the commanded motion
    (0: legged_gym's task, no load)."""
    load_range: tuple[float, float] = (0.0, 60.0)
    """[N] magnitude of that load, uniform in this range (the 11 kg box's friction at mu 0.5 is 54 N)."""
    error_memory_s: float = 0.0
    """[s] time constant of the velocity-error memory appended to the observation (module docstring;
    0: none, the 48-value observation of legged_gym)."""
    fall_tilt_rad: float = 1.0
    min_height: float = 0.15
    """[m] trunk origin below this height is a fall."""
    only_positive_rewards: bool = True
    # reward weights (per second; each term is multiplied by the control period)
    w_track_lin: float = 1.0
    w_track_ang: float = 0.5
    w_lin_vel_z: float = -2.0
    w_ang_vel_xy: float = -0.05
    w_torques: float = -2.0e-4
    w_dof_acc: float = -2.5e-7
    w_action_rate: float = -0.01
    w_orientation: float = -1.0
    w_feet_air_time: float = 1.0
    tracking_sigma: float = 0.25
    """[(m/s)^2, (rad/s)^2] width of the tracking rewards exp(-err^2 / tracking_sigma) (legged_gym's 0.25)."""

    def __post_init__(self):
        check_choice("MuJoCo backend", self.mujoco, MUJOCO_BACKENDS)
        if not isinstance(self.num_envs, int) or self.num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {self.num_envs!r}")
        if not isinstance(self.decimation, int) or self.decimation < 1:
            raise ValueError(f"decimation must be a positive integer, got {self.decimation!r}")
        for name in ("sim_dt", "episode_length_s", "command_resample_s", "push_interval_s", "action_scale", "kp"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if self.friction_range[0] <= 0 or self.friction_range[1] < self.friction_range[0]:
            raise ValueError(f"friction_range must be (low, high) with 0 < low <= high, got {self.friction_range!r}")
        for name in ("zero_command_prob", "turn_prob", "load_prob"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        if not 0.0 <= self.load_range[0] <= self.load_range[1]:
            raise ValueError(f"load_range [N] must be (low, high) with 0 <= low <= high, got {self.load_range!r}")
        if not (isinstance(self.error_memory_s, (int, float)) and math.isfinite(self.error_memory_s)
                and self.error_memory_s >= 0):
            raise ValueError(f"error_memory_s [s] must be a finite number >= 0 (0: no memory), got {self.error_memory_s!r}")
        if not (isinstance(self.tracking_sigma, (int, float)) and math.isfinite(self.tracking_sigma)
                and self.tracking_sigma > 0):
            raise ValueError(f"tracking_sigma [(m/s)^2] must be a finite number > 0, got {self.tracking_sigma!r}")
        if not -5.0 < self.payload_range[0] <= self.payload_range[1]:
            raise ValueError(f"payload_range [kg] must be (low, high) with -5 < low <= high (the trunk is 5.2 kg), "
                             f"got {self.payload_range!r}")

    @property
    def dt(self) -> float:
        """[s] policy (control) period."""
        return self.sim_dt * self.decimation

    @property
    def obs_dim(self) -> int:
        """Observation size: 48, plus 3 with the error memory."""
        return observation_size(self.error_memory_s)


def _quat_rotate_inv(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate v [..., 3] by the inverse of unit quaternions q [..., 4] (x, y, z, w)."""
    xyz, w = q[..., :3], q[..., 3:4]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v - w * t + torch.cross(xyz, t, dim=-1)


def _quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    xyz, w = q[..., :3], q[..., 3:4]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v + w * t + torch.cross(xyz, t, dim=-1)


# ---------------------------------------------------------------------------------- the task
class LocomotionTask:
    """Batched velocity-tracking task (module docstring): ``reset()`` -> obs [N, ``cfg.obs_dim``];
    ``step(actions [N, 12])`` -> (obs, reward [N], terminated [N], truncated [N], info); terminated or
    truncated environments are reset inside ``step`` (the returned obs is the reset one)."""

    def __init__(self, cfg: LocomotionTaskConfig | None = None, params: LeggedRobotParams | None = None):
        self.cfg = cfg = cfg or LocomotionTaskConfig()
        self.params = params or LeggedRobotParams()
        self.device = cfg.device
        self.tdevice = torch.device(cfg.device)
        n = self.num_envs = cfg.num_envs
        self.generator = torch.Generator().manual_seed(cfg.seed)
        """Commands, loads and resets are drawn on the CPU and moved to ``device``: the same seeded
        task on CUDA and on the CPU draws the same numbers (CUDA's own generator would not)."""
        self._build(n)
        self.max_episode_steps = int(round(cfg.episode_length_s / cfg.dt))
        self.resample_steps = max(1, int(round(cfg.command_resample_s / cfg.dt)))
        self.push_steps = max(1, int(round(cfg.push_interval_s / cfg.dt)))
        dev = self.tdevice
        self.commands_t = torch.zeros(n, 3, device=dev)
        self.commands = wp.from_torch(self.commands_t, dtype=wp.vec3)
        self.load_t = torch.zeros(n, device=dev)
        """[N] magnitude of each robot's horizontal load (module docstring), drawn with its command."""
        self._body_f_t = torch.zeros(n, BODIES_PER_ROBOT, 6, device=dev)
        self._body_f = wp.from_torch(self._body_f_t.view(-1, 6), dtype=wp.spatial_vector)
        self.actions_t = torch.zeros(n, ACTION_DIM, device=dev)
        self.last_action_t = torch.zeros(n, ACTION_DIM, device=dev)
        self.targets_t = torch.zeros(n, ACTION_DIM, device=dev)
        self.torques_t = torch.zeros(n, ACTION_DIM, device=dev)
        self._all = wp.ones(n, dtype=wp.int32, device=cfg.device)
        self.obs_t = torch.zeros(n, cfg.obs_dim, device=dev)
        self._wp = {k: wp.from_torch(getattr(self, k + "_t")) for k in ("actions", "last_action", "targets", "torques", "obs")}
        self.memory_t = torch.zeros(n, MEMORY_DIM, device=dev)
        """Velocity-error memory (vx [m s], vy [m s], wz [rad]) per robot, when ``error_memory_s`` > 0."""
        self._memory = wp.from_torch(self.memory_t, dtype=wp.vec3)
        self.episode_step = torch.zeros(n, dtype=torch.long, device=dev)
        self.air_time = torch.zeros(n, 4, device=dev)
        self.prev_contact = torch.zeros(n, 4, dtype=torch.bool, device=dev)
        self.prev_qd = torch.zeros(n, LEG_JOINTS, device=dev)

    # ------------------------------------------------------------------ scene
    def _build(self, n: int) -> None:
        from physics.legged_env import _SolverMuJoCo  # the legged scene's solver (fast body-pair excludes)

        cfg, device = self.cfg, self.cfg.device
        use_c = cfg.mujoco == "c" or (cfg.mujoco == "auto" and not device.startswith("cuda"))
        if use_c and device.startswith("cuda"):
            raise ValueError(f"mujoco='c' runs on the CPU only, got device={device!r}")
        robot = LeggedRobot(self.params)
        world = newton.ModelBuilder()
        robot.add_to_builder(world, 0.0, 0.0, "robot")
        self.offsets = legged.env_offsets(n, tiled=use_c)
        builder = newton.ModelBuilder()
        builder.add_ground_plane(cfg=newton.ModelBuilder.ShapeConfig(mu=cfg.friction_range[0]), label="ground")
        builder.replicate(world, n, separate_worlds=not use_c,
                          xforms=[wp.transform((float(x), float(y), 0.0), wp.quat_identity()) for x, y in self.offsets])
        self.model = model = builder.finalize(device=device)
        if model.body_count != n * BODIES_PER_ROBOT or model.joint_coord_count != n * Q_PER_ROBOT:
            raise RuntimeError("the replicated locomotion scene has an unexpected layout")
        model.shape_gap.zero_()
        # randomisation, fixed per robot: foot friction and trunk payload
        rng = np.random.default_rng(cfg.seed)
        labels = np.array(model.shape_label)
        feet = np.flatnonzero([lbl.endswith("_foot") for lbl in labels])
        self.foot_friction = rng.uniform(*cfg.friction_range, n).astype(np.float32)
        mu = model.shape_material_mu.numpy()
        mu[feet] = np.repeat(self.foot_friction, 4)
        model.shape_material_mu.assign(mu)
        trunks = np.arange(n) * BODIES_PER_ROBOT
        self.payload = rng.uniform(*cfg.payload_range, n).astype(np.float32)
        mass = model.body_mass.numpy()
        inertia = model.body_inertia.numpy()
        scale = (mass[trunks] + self.payload) / mass[trunks]
        mass[trunks] *= scale
        inertia[trunks] *= scale[:, None, None]
        model.body_mass.assign(mass)
        model.body_inertia.assign(inertia)
        model.body_inv_mass.assign(np.where(mass > 0, 1.0 / np.maximum(mass, 1e-12), 0.0).astype(np.float32))
        model.body_inv_inertia.assign(np.linalg.inv(inertia).astype(np.float32))
        sizes = {"njmax_nnz": 2048 * n} if use_c else {"nconmax": 16, "njmax": 128}
        # no inactive weld on the free trunk (kinematic_switchable_roots): nothing switches it to kinematic;
        # the transport environment's default integrator (MuJoCo's Euler), where the policy is deployed
        self.solver = _SolverMuJoCo(model, use_mujoco_cpu=use_c, own_masks=use_c, kinematic_switchable_roots=False,
                                    integrator=EnvConfig.mujoco_integrator, **sizes)
        if use_c:
            m = self.solver.mj_model
            geom_shape = self.solver.mjc_geom_to_newton_shape.numpy()[0]
            for g in range(m.ngeom):  # robots touch the ground only (no self-collision; robots 40 m apart)
                if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
                    continue
                ground = geom_shape[g] == 0
                m.geom_contype[g], m.geom_conaffinity[g] = (1, 2) if ground else (2, 1)
        self.state_0, self.state_1 = model.state(), model.state()
        self.control = model.control()
        ints = lambda v: wp.array(np.asarray(v, dtype=np.int32), dtype=wp.int32, device=device)  # noqa: E731
        self.trunk_body = ints(trunks)
        self.leg_q = ints(np.arange(n) * Q_PER_ROBOT + 7)
        self.leg_dof = ints(np.arange(n) * DOF_PER_ROBOT + 6)
        self.total_mass = float(self.params.mass) + self.payload
        self._offsets_t = torch.as_tensor(self.offsets, device=self.tdevice)
        p = self.params
        self._q_lo = torch.tensor([p.abduction_range[0], p.hip_range[0], p.knee_range[0]] * 4, device=self.tdevice)
        self._q_hi = torch.tensor([p.abduction_range[1], p.hip_range[1], p.knee_range[1]] * 4, device=self.tdevice)
        self._bind_views()

    def _bind_views(self) -> None:
        n = self.num_envs
        self.joint_q = wp.to_torch(self.state_0.joint_q).view(n, Q_PER_ROBOT)
        self.joint_qd = wp.to_torch(self.state_0.joint_qd).view(n, DOF_PER_ROBOT)
        self.body_q = wp.to_torch(self.state_0.body_q).view(n, BODIES_PER_ROBOT, 7)
        self.body_qd = wp.to_torch(self.state_0.body_qd).view(n, BODIES_PER_ROBOT, 6)

    # ------------------------------------------------------------------ resets and commands
    def _uniform(self, shape, lo, hi) -> torch.Tensor:
        return lo + (hi - lo) * _rand(self.generator, shape, self.tdevice)

    def _resample_commands(self, mask: torch.Tensor) -> None:
        k = int(mask.sum())
        if k == 0:
            return
        rng = torch.tensor(self.cfg.command_range, device=self.tdevice)
        c = (2.0 * _rand(self.generator, (k, 3), self.tdevice) - 1.0) * rng
        zero = _rand(self.generator, k, self.tdevice) < self.cfg.zero_command_prob
        c[zero] = 0.0
        if self.cfg.turn_prob > 0.0:  # no draws at 0: legged_gym's random stream stays as it was
            turn = _rand(self.generator, k, self.tdevice) < self.cfg.turn_prob
            c[turn & ~zero, :2] = 0.0
        self.commands_t[mask] = c
        if self.cfg.load_prob == 0.0:  # no draws: the unloaded task's random stream stays as it was
            return
        lo, hi = self.cfg.load_range
        loaded = _rand(self.generator, k, self.tdevice) < self.cfg.load_prob
        self.load_t[mask] = torch.where(loaded, self._uniform(k, lo, hi), torch.zeros(k, device=self.tdevice))

    def load_force(self) -> torch.Tensor:
        """[N, 3] world-frame force [N] on each trunk now: ``load_t`` against the commanded planar
        velocity, rotated by the trunk's heading (zero below a 0.1 m/s planar command)."""
        yaw = yaw_from_quat(self.body_q[:, 0, 3:7])
        cos, sin = torch.cos(yaw), torch.sin(yaw)
        c = self.commands_t[:, :2]
        speed = c.norm(dim=-1)
        d = torch.stack([cos * c[:, 0] - sin * c[:, 1], sin * c[:, 0] + cos * c[:, 1], torch.zeros_like(cos)], -1)
        d = d / speed.clamp(min=1e-6).unsqueeze(-1)
        return -(self.load_t * (speed > 0.1)).unsqueeze(-1) * d

    def reset_envs(self, mask: torch.Tensor) -> None:
        """Put the robots in ``mask`` [N] (bool) at their origin with a random heading, the legs near the
        standing pose and the trunk moving (``reset_joint_scale``, ``reset_speed``)."""
        k = int(mask.sum())
        if k == 0:
            return
        yaw = self._uniform(k, -math.pi, math.pi)
        q = torch.zeros(k, Q_PER_ROBOT, device=self.tdevice)
        q[:, :2] = self._offsets_t[mask]
        q[:, 5] = torch.sin(0.5 * yaw)
        q[:, 6] = torch.cos(0.5 * yaw)
        lo, hi = self.cfg.reset_joint_scale
        q[:, 7:] = torch.tensor(self.params.standing_pose, device=self.tdevice).repeat(4) * self._uniform((k, LEG_JOINTS), lo, hi)
        q[:, 7:] = torch.maximum(torch.minimum(q[:, 7:], self._q_hi), self._q_lo)
        # trunk height: the lowest foot sphere 5 mm above the ground (abduction neglected, it only lifts a foot)
        legs = q[:, 7:].view(k, 4, 3)
        drop = self.params.thigh_length * torch.cos(legs[..., 1]) + self.params.calf_length * torch.cos(legs[..., 1] + legs[..., 2])
        q[:, 2] = drop.amax(-1).clamp(min=0.05) + self.params.foot_radius + 0.005
        self.joint_q[mask] = q
        qd = torch.zeros(k, DOF_PER_ROBOT, device=self.tdevice)
        qd[:, :6] = self._uniform((k, 6), -self.cfg.reset_speed, self.cfg.reset_speed)
        self.joint_qd[mask] = qd
        newton.eval_fk(self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0)
        self.episode_step[mask] = 0
        self.last_action_t[mask] = 0.0
        self.air_time[mask] = 0.0
        self.prev_contact[mask] = False
        self.prev_qd[mask] = 0.0
        self.memory_t[mask] = 0.0
        self._resample_commands(mask)

    def reset(self) -> torch.Tensor:
        self.reset_envs(torch.ones(self.num_envs, dtype=torch.bool, device=self.tdevice))
        return self.observe()

    # ------------------------------------------------------------------ stepping
    def observe(self) -> torch.Tensor:
        wp.launch(locomotion_observation, dim=self.num_envs, device=self.device,
                  inputs=[self.state_0.body_q, self.state_0.body_qd, self.state_0.joint_q, self.state_0.joint_qd,
                          self.trunk_body, self.leg_q, self.leg_dof, self.commands, self._wp["last_action"],
                          wp.vec3(*self.params.standing_pose), wp.vec3(*self.cfg.command_range), self._all],
                  outputs=[self._wp["obs"]])
        self._error_memory(update=False)
        return self.obs_t.clone()

    def _error_memory(self, update: bool) -> None:
        """Write the memory into the observation buffer; with ``update``, advance it by one policy step
        with the error the buffer's observation shows (the one the policy acts on now)."""
        if self.cfg.error_memory_s > 0:
            wp.launch(error_memory, dim=self.num_envs, device=self.device,
                      inputs=[self._all, math.exp(-self.cfg.dt / self.cfg.error_memory_s), self.cfg.dt, int(update)],
                      outputs=[self._memory, self._wp["obs"]])

    def simulate(self, actions: torch.Tensor) -> None:
        """One policy step of physics: joint targets from ``actions`` [N, 12], ``decimation`` substeps
        of joint PD and SolverMuJoCo."""
        cfg, p = self.cfg, self.params
        self.actions_t.copy_(actions)
        wp.launch(policy_targets, dim=(self.num_envs, ACTION_DIM), device=self.device,
                  inputs=[self._wp["actions"], self._all, wp.vec3(*p.standing_pose), cfg.action_scale, ACTION_CLIP],
                  outputs=[self._wp["targets"], self._wp["last_action"]])
        s0, s1 = self.state_0, self.state_1
        loaded = cfg.load_prob > 0.0
        if loaded:  # held over the policy step, applied at the trunk's centre of mass
            self._body_f_t[:, 0, :3] = self.load_force()
        for _ in range(cfg.decimation):
            wp.launch(joint_pd, dim=(self.num_envs, ACTION_DIM), device=self.device,
                      inputs=[s0.joint_q, s0.joint_qd, self._wp["targets"], self.leg_q, self.leg_dof, cfg.kp, cfg.kd,
                              p.torque_limit_hip, p.torque_limit_knee],
                      outputs=[self._wp["torques"], self.control.joint_f])
            s0.clear_forces()
            if loaded:
                wp.copy(s0.body_f, self._body_f)
            self.solver.step(s0, s1, self.control, None, cfg.sim_dt)
            s0, s1 = s1, s0
        if s0 is not self.state_0:
            self.state_0.assign(s0)

    def trunk_velocity(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Base-frame linear [N, 3] and angular [N, 3] velocity, gravity direction in the base frame [N, 3]."""
        rot = self.body_q[:, 0, 3:7]
        v = _quat_rotate_inv(rot, self.body_qd[:, 0, :3])
        w = _quat_rotate_inv(rot, self.body_qd[:, 0, 3:6])
        g = _quat_rotate_inv(rot, torch.tensor([0.0, 0.0, -1.0], device=self.tdevice).expand_as(v))
        return v, w, g

    def foot_contact(self) -> torch.Tensor:
        """[N, 4] whether each foot sphere is within 1 cm of the ground."""
        calves = self.body_q[:, 3::3]  # bodies 3, 6, 9, 12: FR, FL, RR, RL calf
        foot = calves[..., :3] + _quat_rotate(calves[..., 3:7], torch.tensor([0.0, 0.0, -self.params.calf_length],
                                                                             device=self.tdevice).expand(*calves.shape[:2], 3))
        return foot[..., 2] < self.params.foot_radius + 0.01

    def reward_terms(self, prev_action: torch.Tensor, trunk=None) -> dict[str, torch.Tensor]:
        """Each term [N] already weighted and times the control period (module docstring); ``trunk``:
        :meth:`trunk_velocity` of the current state if already computed."""
        cfg = self.cfg
        v, w, g = self.trunk_velocity() if trunk is None else trunk
        c = self.commands_t
        qd = self.joint_qd[:, 6:]
        contact = self.foot_contact()
        first = contact & ~self.prev_contact
        self.air_time += cfg.dt
        air = ((self.air_time - 0.5) * first).sum(-1) * (c[:, :2].norm(dim=-1) > 0.1)
        self.air_time *= ~contact
        self.prev_contact = contact
        terms = {
            "track_lin": cfg.w_track_lin * torch.exp(-(c[:, :2] - v[:, :2]).square().sum(-1) / cfg.tracking_sigma),
            "track_ang": cfg.w_track_ang * torch.exp(-(c[:, 2] - w[:, 2]).square() / cfg.tracking_sigma),
            "lin_vel_z": cfg.w_lin_vel_z * v[:, 2].square(),
            "ang_vel_xy": cfg.w_ang_vel_xy * w[:, :2].square().sum(-1),
            "torques": cfg.w_torques * self.torques_t.square().sum(-1),
            "dof_acc": cfg.w_dof_acc * ((qd - self.prev_qd) / cfg.dt).square().sum(-1),
            "action_rate": cfg.w_action_rate * (self.last_action_t - prev_action).square().sum(-1),
            "orientation": cfg.w_orientation * g[:, :2].square().sum(-1),
            "feet_air_time": cfg.w_feet_air_time * air,
        }
        self.prev_qd = qd.clone()
        return {k: t * cfg.dt for k, t in terms.items()}

    def fallen(self, trunk=None) -> torch.Tensor:
        """[N] tilt past ``fall_tilt_rad`` or trunk below ``min_height``; ``trunk`` as for :meth:`reward_terms`."""
        _, _, g = self.trunk_velocity() if trunk is None else trunk
        tilt = torch.acos((-g[:, 2]).clamp(-1.0, 1.0))
        return (tilt > self.cfg.fall_tilt_rad) | (self.body_q[:, 0, 2] < self.cfg.min_height)

    def step(self, actions: torch.Tensor):
        prev_action = self.last_action_t.clone()
        self._error_memory(update=True)  # the buffer holds the observation of this state (the last observe)
        self.simulate(actions)
        self.episode_step += 1
        trunk = self.trunk_velocity()
        terms = self.reward_terms(prev_action, trunk)
        reward = sum(terms.values())
        if self.cfg.only_positive_rewards:
            reward = reward.clamp(min=0.0)
        v, w, _ = trunk
        info = {"terms": terms, "velocity": torch.stack([v[:, 0], v[:, 1], w[:, 2]], -1), "commands": self.commands_t.clone()}
        terminated = self.fallen(trunk)
        truncated = (self.episode_step >= self.max_episode_steps) & ~terminated
        info["terminal_obs"] = self.observe()
        resample = (self.episode_step % self.resample_steps == 0) & ~(terminated | truncated)
        self._resample_commands(resample)
        push = (self.episode_step % self.push_steps == 0) & ~(terminated | truncated)
        if self.cfg.push_speed > 0 and bool(push.any()):
            k = int(push.sum())
            self.joint_qd[push, :2] += self._uniform((k, 2), -self.cfg.push_speed, self.cfg.push_speed)
        self.reset_envs(terminated | truncated)
        return self.observe(), reward, terminated, truncated, info
