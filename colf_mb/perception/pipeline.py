"""The perception pipeline of one :class:`physics.TransportEnv`: render, ground, localise, track.

Per perception step, each robot's camera image (resized first where the camera says so, see
:data:`camera.CAMERAS`) is scored against the scenario's two texts (the object, e.g. "Red box",
and the goal landmark, e.g. "Green cylinder"), each similarity map is turned into a world point
(:mod:`localize`) and the trackers keep the estimates (:mod:`tracker`). :meth:`Perception.observe`
returns the observation dict with o_obj / o_goal replaced by the estimates; the critic groups keep
the simulator's state (they exist for training only).

Who searches for what (:meth:`Perception.searching`): a robot rotates in place until it has seen
every target its policy conditions on: the leader the object and the goal; the follower the
object, and the goal too where its policy takes one (MAPPO, MAPPO (AAC): ``follower_searches_goal``,
set by :class:`~colf_mb.perception.wrapper.PerceivingController` from the controller). Every robot
holds its last estimate when nothing passes the threshold. With ``leader="oracle"`` the leader
gets the true object and goal (the paper's assumption that the leader recognises both correctly)
and never searches; the follower still perceives. With ``object_touch`` a robot touching the box takes
the box's range from the touch (the camera no longer sees its near face there), keeping the bearing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch

from colf_mb.perception.camera import CameraPose, CameraSpec, OnboardCameras, camera_spec, grounding_images
from colf_mb.perception.localize import Detection, LocalizeConfig, localize
from colf_mb.perception.tracker import TargetTracker
from physics.observations import rotate_to_frame

TARGETS = ("object", "goal")
PERCEPTION_MODES = ("oracle", "builtin", "clipseg")
"""``oracle``: ground truth (no perception); the others name the grounder."""
LEADER_MODES = ("perceive", "oracle")
"""``perceive``: the leader grounds the texts in its own images, as the follower does; ``oracle``:
the leader gets the true object and goal (the CoLF paper's assumption during execution)."""


@dataclass
class PerceptionConfig:
    grounder: str = "builtin"
    """``builtin`` or ``clipseg`` (see :mod:`grounding`)."""
    camera: CameraSpec | str = field(default_factory=CameraSpec)
    """A :class:`CameraSpec` or a preset name of :data:`camera.CAMERAS` (``fast``, ``paper``)."""
    localize: LocalizeConfig = field(default_factory=LocalizeConfig)
    every: int = 1
    """Perceive every ``every`` control steps (1: at 50 Hz); in between estimates are held."""
    search_rate: float = 0.8
    """Yaw rate [rad/s] of the in-place rotation before a robot's first detection."""
    follower_searches_goal: bool | None = None
    """Whether the follower searches for the goal as well as the object. None (default): the
    wrapper decides from the controller (yes where the follower's policy takes a goal, MAPPO and
    MAPPO (AAC); no for the CoLF follower, which never observes it)."""
    leader: str = "perceive"
    """:data:`LEADER_MODES`: ``perceive`` or ``oracle``."""
    goal_keep_ratio: float = 0.0
    """The goal landmark stands still: with r > 0 a goal detection replaces a robot's estimate only if
    its mask has at least r times the pixels of the largest goal mask that robot has seen this episode
    (a landmark half hidden behind the box gives an estimate up to its radius short,
    :class:`~colf_mb.perception.tracker.TargetTracker`); 0: every detection replaces it (the paper's rule)."""
    object_touch: bool = False
    """False: the box estimate comes from the camera alone (the paper's rule). True: while a robot
    touches the box (its contact sensing, ``env.box_contact``), its box estimate is put at
    ``object_range`` from it on its current bearing: at contact the camera, 0.40 m above the base,
    no longer sees the box's near face, and its estimate lies about 0.3 m beyond the centre
    (docs/results.md)."""
    object_range: float | None = None
    """[m] with ``object_touch``: the robot-to-box-centre distance at contact; None: the robot's
    contact reach plus half the box's side (0.275 + 0.295 m on legs, 0.30 + 0.295 m on ``base``),
    a face-on touch."""
    object_text: str | None = None
    """Instruction naming the object; default: the scenario's task (:mod:`tasks`)."""
    goal_text: str | None = None
    weights: str | None = None
    """Built-in grounder checkpoint (default: the shipped one)."""
    clipseg_dir: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.every, int) or self.every < 1:
            raise ValueError(f"every must be a positive integer, got {self.every!r}")
        if self.search_rate <= 0:
            raise ValueError(f"search_rate must be positive [rad/s], got {self.search_rate}")
        self.camera = camera_spec(self.camera)
        if self.leader not in LEADER_MODES:
            raise ValueError(f"unknown leader perception {self.leader!r}; valid choices: {', '.join(LEADER_MODES)}")
        if self.object_range is not None and not (math.isfinite(self.object_range) and 0.0 < self.object_range <= 2.0):
            raise ValueError(f"object_range must be None or in (0, 2] m, got {self.object_range}")
        if not 0.0 <= self.goal_keep_ratio <= 1.0:
            raise ValueError(f"goal_keep_ratio must be in [0, 1] (a fraction of the largest goal mask seen), got {self.goal_keep_ratio}")


class Perception:
    def __init__(self, env, cfg: PerceptionConfig | None = None, grounder=None):
        from colf_mb.perception.grounding import make_grounder
        from colf_mb.perception.tasks import get_task

        self.env, self.cfg = env, cfg or PerceptionConfig()
        task = get_task(env.cfg.scenario)
        self.texts = (self.cfg.object_text or task.object_text, self.cfg.goal_text or task.goal_text)
        self.device = env.device
        self.grounder = grounder or make_grounder(self.cfg.grounder, env.device, self.cfg.weights, self.cfg.clipseg_dir)
        if getattr(self.grounder, "name", "") == "builtin":
            from colf_mb.perception.vocabulary import tokenize

            for text in self.texts:
                tokenize(text)  # unknown words fail here, not at the first step
        self.cameras = OnboardCameras(env, self.cfg.camera)
        self.follower_searches_goal = bool(self.cfg.follower_searches_goal)
        """Set by the wrapper where ``cfg.follower_searches_goal`` is None (see the module docstring)."""
        n = env.num_envs
        self.trackers = {"object": TargetTracker(n, env.device), "goal": TargetTracker(n, env.device, self.cfg.goal_keep_ratio)}
        self.object_range = self.cfg.object_range
        """[m] (``object_touch``) the robot-to-box-centre distance at contact."""
        if self.object_range is None:
            from physics.scene import BOX_SIZE

            self.object_range = env.robot_model.params.contact_reach + 0.5 * min(BOX_SIZE[:2])
        self.errors: dict[str, list[torch.Tensor]] = {t: [] for t in (*TARGETS, "goal_nearest")}
        self.steps = 0
        self.last: dict | None = None

    # ------------------------------------------------------------------ steps
    def reset(self, mask: torch.Tensor | None = None) -> None:
        mask = torch.ones(self.env.num_envs, dtype=torch.bool, device=self.device) if mask is None else mask.to(self.device)
        for tracker in self.trackers.values():
            tracker.reset(mask)

    def _robot_frame_state(self) -> tuple[torch.Tensor, torch.Tensor]:
        pose = self.env.robot_pose
        return pose[..., :2], pose[..., 2]

    def perceive(self, active: torch.Tensor | None = None) -> dict[str, Detection]:
        """Render all cameras, ground both texts, localise and update the trackers.
        Returns the detections per target (views flattened to [N * 2])."""
        frame = self.cameras.render()
        n, s = self.env.num_envs, self.cameras.spec
        rgb = grounding_images(frame.rgb.reshape(n * 2, s.height, s.width, 3), s)
        maps = self.grounder.similarity_multi(rgb, [list(self.texts)] * (n * 2))
        pose = CameraPose(frame.pose.position.reshape(-1, 3), frame.pose.rotation.reshape(-1, 3, 3))
        depth = frame.depth.reshape(n * 2, s.height, s.width)
        detections = {}
        for k, target in enumerate(TARGETS):
            det = localize(maps[:, k], depth, pose, s, self.cfg.localize)
            detections[target] = det
            found = det.found.view(n, 2)
            self.trackers[target].update(found, det.point[:, :2].reshape(n, 2, 2), active, self.env.episode_step, det.pixels.view(n, 2))
        if self.cfg.object_touch:
            self.trackers["object"].set_range(self.env.robot_pose[..., :2], self.object_range, self.env.box_contact, active)
        self._record_errors(detections)
        self.last = {"frame": frame, "maps": maps.view(n, 2, len(TARGETS), *maps.shape[-2:]), "detections": detections}
        self.steps += 1
        return detections

    def _record_errors(self, detections: dict[str, Detection]) -> None:
        """Errors [m] of this step's detections against the truth (diagnostics only)."""
        env, n = self.env, self.env.num_envs
        truth_obj = env.object_pose[:, None, :2].expand(n, 2, 2)
        truth_goal = env._goal_xy()
        landmarks = env.goal_pos
        for target, truth in (("object", truth_obj), ("goal", truth_goal)):
            det = detections[target]
            found = det.found.view(n, 2)
            est = det.point[:, :2].view(n, 2, 2)
            self.errors[target].append((est - truth).norm(dim=-1)[found].cpu())
            if target == "goal":
                nearest = (est[:, :, None] - landmarks[:, None]).norm(dim=-1).min(-1).values
                self.errors["goal_nearest"].append(nearest[found].cpu())

    def estimates(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Current (o_obj, o_goal) estimates [N, 2, 2] [m] in each robot's base frame (the leader's
        row is the truth with ``leader="oracle"``)."""
        xy, yaw = self._robot_frame_state()
        o_obj, o_goal = self.trackers["object"].in_robot_frame(xy, yaw), self.trackers["goal"].in_robot_frame(xy, yaw)
        if self.cfg.leader == "oracle":
            true_obj, true_goal = truth_in_robot_frame(self.env)
            o_obj, o_goal = o_obj.clone(), o_goal.clone()
            o_obj[:, 0], o_goal[:, 0] = true_obj[:, 0].to(o_obj), true_goal[:, 0].to(o_goal)
        return o_obj, o_goal

    def searching(self) -> torch.Tensor:
        """[N, 2] bool: robot has not yet seen every target it needs (it should rotate in place):
        the leader the object and the goal (never, with ``leader="oracle"``), the follower the
        object, and the goal where ``follower_searches_goal``."""
        need = self.trackers["object"].seen.clone()
        goal_seen = self.trackers["goal"].seen
        need[:, 0] &= goal_seen[:, 0]
        if self.follower_searches_goal:
            need[:, 1] &= goal_seen[:, 1]
        if self.cfg.leader == "oracle":
            need[:, 0] = True
        return ~need

    def observe(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``obs`` with o_obj / o_goal of every robot replaced by the estimates."""
        o_obj, o_goal = (t.to(obs["symmetric"].device) for t in self.estimates())
        return replace_targets(obs, o_obj, o_goal)

    def stats(self) -> dict:
        """Detection / hold / search fractions per target and median estimate errors of detections."""
        out = {"grounder": self.grounder.name, "texts": list(self.texts), "perception_steps": self.steps,
               "camera": self.cameras.spec.label, "leader": self.cfg.leader, "follower_searches_goal": self.follower_searches_goal,
               "goal_keep_ratio": self.cfg.goal_keep_ratio, "localize_component": self.cfg.localize.component,
               "object_touch": self.cfg.object_touch, "object_range_m": self.object_range if self.cfg.object_touch else None}
        for target in TARGETS:
            out[target] = self.trackers[target].summary(self.env.dt)
        for name, errs in self.errors.items():
            e = torch.cat(errs) if errs else torch.zeros(0)
            out[f"{name}_error_median_m"] = float(e.median()) if e.numel() else float("nan")
        return out


UNPERCEIVED = ("follower_motion",)
"""Observation groups that :func:`replace_targets` leaves out: they hold the box's velocity, which
perception does not estimate (their ground truth must not reach a perceiving policy)."""


def replace_targets(obs: dict[str, torch.Tensor], o_obj: torch.Tensor, o_goal: torch.Tensor) -> dict[str, torch.Tensor]:
    """Observation dict with o_obj [N, 2, 2] and o_goal [N, 2, 2] (robot frames) swapped in:
    ``symmetric`` [..., 0:2] and [..., 2:4], ``leader`` (robot 0's row), ``follower`` [:, 0:2]."""
    sym = obs["symmetric"].clone()
    sym[..., 0:2] = o_obj
    sym[..., 2:4] = o_goal
    follower = obs["follower"].clone()
    follower[:, 0:2] = o_obj[:, 1]
    kept = {k: v for k, v in obs.items() if k not in UNPERCEIVED}  # what perception cannot estimate is not passed on
    return {**kept, "symmetric": sym, "leader": sym[:, 0].clone(), "follower": follower}


def truth_in_robot_frame(env) -> tuple[torch.Tensor, torch.Tensor]:
    """True (o_obj, o_goal) [N, 2, 2] of the environment (for checks)."""
    pose = env.robot_pose
    o_obj = rotate_to_frame(env.object_pose[:, None, :2] - pose[..., :2], pose[..., 2])
    o_goal = rotate_to_frame(env._goal_xy() - pose[..., :2], pose[..., 2])
    return o_obj, o_goal
