"""Hyperparameters of one training run, in one dataclass.

Each field carries a docstring (the string literal right below it); :func:`field_docs` reads them
so that ``colf-mb train --help`` shows the same text as this file. Defaults follow rsl_rl's PPO
and the MAPPO paper unless a comment says otherwise.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import functools
import inspect
import textwrap
from dataclasses import dataclass

from physics.config import EnvConfig, check_choice, check_device, check_number


ACTION_MAPS = ("clip", "envelope")
"""Choices of ``TrainConfig.action_map``."""

INIT_FROM_OBS_STATS = ("auto", "keep", "refit")
"""Choices of ``TrainConfig.init_from_obs_stats``."""

RUN_OWNED_ENV_FIELDS = ("device", "seed", "check_nan")
"""``EnvConfig`` fields that a training run sets itself: ``device`` and ``seed`` from the run's own,
``check_nan`` from ``env_check_nan``. They are not options of ``colf-mb train`` and not saved with
the environment in ``config.json``."""

LEGACY_ENV_FIELDS = ("num_envs", "scenario", "contact", "robot", "box_mass", "box_friction", "episode_length_s",
                     "cuda_graph")
"""Environment fields that configs saved before :attr:`TrainConfig.env` existed kept at the top level
(:meth:`TrainConfig.from_dict` moves them into ``env``)."""

UPDATE_PRECISIONS = ("auto", "float32", "bfloat16")
"""Valid ``TrainConfig.update_precision`` values."""


def resolve_update_precision(precision: str, device: str) -> str:
    """``auto`` -> bfloat16 on a CPU with bfloat16 matrix units (AMX or AVX-512-BF16:
    :func:`physics.hardware.bf16_is_fast`), float32 elsewhere: on CUDA, where float32 measured
    faster, and on AVX2-only CPUs, where bfloat16 autocast ran 256-environment training 18 times
    slower (AMD EPYC, issue 18: 338 against 6,165 env-steps/s). Other values are returned as they are."""
    if precision != "auto":
        return precision
    from physics.hardware import bf16_is_fast

    return "bfloat16" if bf16_is_fast(device) else "float32"


@dataclass
class TrainConfig:
    """Everything that defines a training run; saved as ``config.json`` beside its checkpoints."""

    # --- run ---------------------------------------------------------------------------------
    method: str = "colf"
    """Learning method: mappo, mappo_aac, colf, colf_no_aac, colf_no_ce (the paper's) or colf_motion (CoLF whose
    follower also sees the box's velocity; see rl/methods.py)."""
    seed: int = 0
    """Seed of the environment, the network initialisation and the sampling."""
    device: str = "cpu"
    """Torch device of environment, networks and rollout storage, e.g. cpu or cuda:0."""
    total_steps: int = 10_000_000
    """Training budget in environment steps (summed over environments); rounded up to whole iterations."""
    out: str = "runs"
    """Parent folder of the run folder <method>_seed<seed>_<YYYYmmdd-HHMMSS>."""
    run_name: str = ""
    """Run folder name inside --out; empty: <method>_seed<seed>_<time>."""
    torch_threads: int = 0
    """torch.set_num_threads for CPU training; 0 leaves torch's default."""
    action_map: str = "clip"
    """How the policies' actions become the robots' commands (vx, vy [m/s], wz [rad/s]). clip: the action is
    the command, clipped to the action limit (1 m/s, 1 m/s, 1 rad/s). envelope (robot=legged with the trot):
    each action is clipped to [-1, 1] and scaled by the trot's command envelope (0.8 m/s, 0.3 m/s, 0.8 rad/s),
    so exploration noise in one axis (sideways: 0.3 m/s) no longer shrinks the others when the trot scales
    a command onto its envelope. Saved with the checkpoint; evaluation and export apply the same map."""
    distributed: bool = False
    """Data-parallel training under torchrun (torch.distributed): each of the WORLD_SIZE processes runs num_envs environments and a copy of the networks, on cuda:<LOCAL_RANK> with --device cuda or on the CPU (gloo) with --device cpu; gradients, normaliser statistics and the adaptive learning rate's KL are averaged over ranks, total_steps counts all ranks' env-steps, rank 0 alone writes the run folder and the console (see rl/distributed.py)."""

    # --- environment -------------------------------------------------------------------------
    env: EnvConfig = dataclasses.field(default_factory=EnvConfig)
    """The environment (:class:`physics.config.EnvConfig`; on the CLI each of its fields is an option of
    the same name, e.g. --num-envs, --scenario). Its device, seed and check_nan follow the run's
    device, seed and env_check_nan (see :data:`RUN_OWNED_ENV_FIELDS`)."""
    randomize_episode_start: bool = True
    """Start training with each environment's episode step counter drawn uniformly from [0, max_episode_steps), so time-outs are spread over iterations instead of hitting every environment at once (rsl_rl does the same)."""
    env_check_nan: str = "auto"
    """Environment's own per-step NaN check (a host sync each step): on, off, or auto (on for cpu, off on a GPU; the learner still checks observations, and reads the environment's record of non-finite states and contact overflows, once per rollout)."""

    # --- PPO ---------------------------------------------------------------------------------
    num_steps_per_env: int = 24
    """Rollout length per environment and iteration [steps]."""
    num_learning_epochs: int = 5
    """Passes over each rollout per iteration."""
    num_mini_batches: int = 4
    """Minibatches per epoch (the rollout's num_envs*num_steps_per_env samples are split evenly)."""
    gamma: float = 0.99
    """Discount factor per control step (50 Hz)."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    clip_param: float = 0.2
    """PPO ratio clip epsilon; also the clip of the value change (in normalised value units)."""
    value_loss_coef: float = 1.0
    """Weight of the clipped value loss."""
    entropy_coef: float = 0.005
    """Weight of the entropy bonus (per robot)."""
    learning_rate: float = 5e-4
    """Adam learning rate (initial value when the schedule is adaptive)."""
    schedule: str = "adaptive"
    """Learning-rate schedule: fixed, or adaptive (rsl_rl: scale by 1.5 to keep approx-KL near --desired-kl)."""
    desired_kl: float = 0.01
    """Target approx-KL of the adaptive schedule."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip, applied separately to leader, follower and critic parameters."""
    ce_coef: float = -1.0
    """CoLF lambda, weight of the follower's cross-entropy loss L_CE; negative: the method's default (0.03 for colf, colf_no_aac and colf_motion, 0 otherwise)."""
    ce_target: str = "sampled"
    """Target of the follower's leader-prediction loss L_CE: sampled, the leader's sampled action (the paper's
    construction; every shipped checkpoint), or clipped, that action clipped to the action bound, as the
    robot executes it (what lies past the clip never reaches the robot; docs/results.md, transfer)."""
    bound_loss_coef: float = 0.0
    """Weight of each actor's bound loss: the squared excess of its mean action over the action bound, where the
    action map clips it (rl_games' bounds loss); 0: off. The loss is reported either way (loss/bound_<robot>)."""
    value_norm_beta: float = 0.99
    """Per-iteration decay of the running mean/std used to normalise the critic's value target."""
    obs_norm: bool = True
    """Normalise actor and critic inputs with running mean/std (statistics frozen at export)."""
    update_precision: str = "auto"
    """Precision of the PPO update's network passes: auto (bfloat16 on CPUs with bfloat16 matrix units, AMX or AVX-512-BF16; float32 elsewhere: on AVX2-only CPUs bfloat16 is many times slower, on CUDA float32 measured faster), float32, or bfloat16 (torch autocast: the matmuls run in bfloat16; parameters, optimiser, losses and the rollout's acting stay float32)."""

    # --- networks ----------------------------------------------------------------------------
    hidden_dims: tuple[int, ...] = (256, 256, 128)
    """Hidden layer widths of every actor and critic MLP (ReLU, linear output)."""
    init_std: float = 0.5
    """Initial standard deviation of every Gaussian policy (state independent) [m/s or rad/s]."""

    # --- logging and checkpoints -------------------------------------------------------------
    log_interval: int = 1
    """Iterations between TensorBoard/progress-bar updates (the only host syncs of the rollout loop)."""
    save_interval: int = 50
    """Iterations between checkpoints (the final one is always written)."""
    progress: bool = True
    """Show a tqdm progress bar."""
    max_wall_s: float = 0.0
    """Stop after this much wall-clock time [s], writing the final checkpoint as at the end of the budget; 0: no limit."""
    resume: str = ""
    """Checkpoint (or run folder, meaning its latest checkpoint) to continue; the run keeps its folder and config."""
    init_from: str = ""
    """Checkpoint, run folder or shipped policy name whose network weights (and observation
    statistics) start this new run: fine-tuning, e.g. a policy trained on robot=base continued on
    robot=legged. Same method and network required, except that a colf checkpoint may start colf_motion (the
    follower's extra inputs start at zero weight); optimiser, iteration and env-steps start fresh."""
    init_from_std: float = 0.0
    """With init_from: set every actor's exploration standard deviation to this value [m/s or
    rad/s] instead of the checkpoint's (its follower's leader-prediction std is kept); 0: keep the checkpoint's."""
    init_from_obs_stats: str = "auto"
    """With init_from: the observation normalisers' running statistics. keep: the checkpoint's, folded on
    as in one run; refit: the checkpoint's for the first rollout only, then this run's data alone (their
    count restarts at 0, so the first update sets them to that rollout's mean and variance); auto: refit
    when the checkpoint was trained on another robot model (EnvConfig.robot), keep otherwise. Features
    that are constant on one model keep a variance near 0 (on base the trunk never tilts: gravity in the
    base frame and vertical velocity), and the legged trunk's tilt then enters the networks at 20 sigma
    and more (docs/results.md, transfer)."""
    overwrite: bool = False
    """Start a fresh run in a --run-name folder that already holds a run, deleting that run's config.json, checkpoints, scalars.jsonl and TensorBoard events first; without it such a folder is refused (continue it with --resume instead)."""

    def __post_init__(self) -> None:
        if isinstance(self.env, dict):
            self.env = EnvConfig(**self.env)
        if not isinstance(self.env, EnvConfig):
            raise ValueError(f"env must be a physics.config.EnvConfig, got {type(self.env).__name__}")
        defaults = EnvConfig.__dataclass_fields__
        for name in ("device", "seed"):
            value, default = getattr(self.env, name), defaults[name].default
            if value not in (default, getattr(self, name)):
                raise ValueError(f"env.{name} must equal the run's {name} ({getattr(self, name)!r}) or be left at its "
                                 f"default, got {value!r}; set TrainConfig.{name} (CLI: --{name}) instead")
        # A copy, so the caller's EnvConfig is not changed; EnvConfig's own checks run in validate().
        self.env = copy.copy(self.env)
        self.env.device, self.env.seed = self.device, self.seed
        self.env.check_nan = self.env_nan_check_enabled

    @property
    def num_envs(self) -> int:
        """Environments of the run (``env.num_envs``)."""
        return self.env.num_envs

    def validate(self) -> None:
        """Raise ValueError naming the bad field and its valid choices."""
        from rl.methods import METHODS

        check_choice("method", self.method, sorted(METHODS))
        check_choice("schedule", self.schedule, ["adaptive", "fixed"])
        check_choice("env_check_nan", self.env_check_nan, ["auto", "on", "off"])
        check_choice("update_precision", self.update_precision, list(UPDATE_PRECISIONS))
        for name in ("total_steps", "num_steps_per_env", "num_learning_epochs",
                     "num_mini_batches", "log_interval", "save_interval"):
            check_number(name, getattr(self, name), 1, integer=True)
        if (self.num_envs * self.num_steps_per_env) % self.num_mini_batches:
            raise ValueError(
                f"num_envs*num_steps_per_env ({self.num_envs * self.num_steps_per_env}) must be divisible "
                f"by num_mini_batches ({self.num_mini_batches})")
        check_number("gamma", self.gamma, 0.0, 1.0, low_open=True)
        check_number("gae_lambda", self.gae_lambda, 0.0, 1.0)
        for name in ("init_std", "learning_rate", "desired_kl", "max_grad_norm", "value_loss_coef"):
            check_number(name, getattr(self, name), 0.0, low_open=True)
        check_number("clip_param", self.clip_param, 0.0, 1.0, low_open=True)
        check_number("entropy_coef", self.entropy_coef, 0.0, hint="use 0 for no entropy bonus")
        check_choice("ce_target", self.ce_target, ["sampled", "clipped"])
        check_number("bound_loss_coef", self.bound_loss_coef, 0.0, hint="use 0 for no bound loss")
        check_number("init_from_std", self.init_from_std, 0.0, hint="use 0 to keep the checkpoint's std")
        check_choice("init_from_obs_stats", self.init_from_obs_stats, list(INIT_FROM_OBS_STATS))
        check_choice("action_map", self.action_map, list(ACTION_MAPS))
        if self.action_map == "envelope" and (self.env.robot, self.env.locomotion) != ("legged", "trot"):
            raise ValueError(f"action_map='envelope' scales actions by the trot's command envelope: it needs robot='legged' "
                             f"with locomotion='trot', got robot={self.env.robot!r}, locomotion={self.env.locomotion!r}; "
                             "use action_map='clip'")
        if self.init_from_std > 0 and not self.init_from:
            raise ValueError(f"init_from_std={self.init_from_std} sets the std of an init_from start; give init_from "
                             "(--init-from) or set the std of a fresh run with init_std (--init-std)")
        check_number("value_norm_beta", self.value_norm_beta, 0.0, 1.0, high_open=True,
                     hint="it is the per-iteration decay of the value statistics (default 0.99)")
        check_number("ce_coef", self.ce_coef, hint="use a negative value (-1) for the method's default")
        check_number("max_wall_s", self.max_wall_s, 0.0, hint="use 0 for no wall-clock limit")
        check_number("torch_threads", self.torch_threads, 0, integer=True, hint="use 0 for torch's default")
        check_number("seed", self.seed, 0, integer=True)
        if not self.hidden_dims or min(self.hidden_dims) <= 0:
            raise ValueError(f"hidden_dims must be non-empty positive widths, got {self.hidden_dims}")
        from rl.methods import get_method, resolve_ce_coef

        resolve_ce_coef(get_method(self.method), self.ce_coef)
        if any(sep in self.run_name for sep in ("/", "\\")) or self.run_name in (".", ".."):
            raise ValueError(f"run_name must be a plain folder name (no path separators, not . or ..), got "
                             f"{self.run_name!r}; put the parent folder in --out")
        if self.resume and self.overwrite:
            raise ValueError("overwrite must be off with resume, got both; --resume continues a run, --overwrite "
                             "starts a fresh one over it: give one of them")
        check_device(self.device)
        # The environment's own checks (choices, ranges, episode length), on the values the run will use.
        EnvConfig(**self.env.to_dict())

    @property
    def env_nan_check_enabled(self) -> bool:
        if self.env_check_nan == "auto":
            return not self.device.startswith("cuda")
        return self.env_check_nan == "on"

    def to_dict(self) -> dict:
        """JSON-ready dict; ``env`` holds the environment's fields except :data:`RUN_OWNED_ENV_FIELDS`."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        data["hidden_dims"] = list(self.hidden_dims)
        data["env"] = {k: v for k, v in self.env.to_dict().items() if k not in RUN_OWNED_ENV_FIELDS}
        return data

    @classmethod
    def from_flat(cls, **options) -> "TrainConfig":
        """Build from one flat set of options, as ``colf-mb train`` has them: the names of
        :func:`option_fields` (run fields, and environment fields other than
        :data:`RUN_OWNED_ENV_FIELDS`). Unknown names are a ``ValueError``."""
        run_names = {f.name for f in dataclasses.fields(cls)} - {"env"}
        env_names = {f.name for f in dataclasses.fields(EnvConfig)} - set(RUN_OWNED_ENV_FIELDS)
        unknown = sorted(set(options) - run_names - env_names)
        if unknown:
            raise ValueError(f"unknown TrainConfig options {unknown}; valid: {sorted(run_names | env_names)}")
        env = EnvConfig(**{k: v for k, v in options.items() if k in env_names})
        return cls(env=env, **{k: v for k, v in options.items() if k in run_names})

    @classmethod
    def from_dict(cls, data: dict) -> "TrainConfig":
        """Build from a saved dict; unknown keys are errors (a config from another version). Configs
        saved before ``env`` existed (environment fields at the top level, :data:`LEGACY_ENV_FIELDS`)
        load too."""
        data = dict(data)
        env = dict(data.pop("env", {}))
        for name in LEGACY_ENV_FIELDS:
            if name in data:
                env.setdefault(name, data.pop(name))
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        env_names = {f.name for f in dataclasses.fields(EnvConfig)} - set(RUN_OWNED_ENV_FIELDS)
        unknown += sorted(f"env.{k}" for k in set(env) - env_names)
        if unknown:
            raise ValueError(f"unknown TrainConfig fields {unknown}; valid: {sorted(names)} and env.{{{', '.join(sorted(env_names))}}}")
        if "hidden_dims" in data:
            data["hidden_dims"] = tuple(int(w) for w in data["hidden_dims"])
        return cls(env=EnvConfig(**env), **data)


def option_fields() -> list[tuple[type, dataclasses.Field]]:
    """The (class, field) pairs behind ``colf-mb train``'s options, in order: TrainConfig's own
    fields, with ``env`` replaced by EnvConfig's fields except :data:`RUN_OWNED_ENV_FIELDS`."""
    out: list[tuple[type, dataclasses.Field]] = []
    for field in dataclasses.fields(TrainConfig):
        if field.name == "env":
            out += [(EnvConfig, f) for f in dataclasses.fields(EnvConfig) if f.name not in RUN_OWNED_ENV_FIELDS]
        else:
            out.append((TrainConfig, field))
    return out


@functools.lru_cache(maxsize=None)
def field_docs(cls: type = TrainConfig) -> dict[str, str]:
    """Map field name -> the docstring written below it in the class body."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body
    docs: dict[str, str] = {}
    for node, following in zip(body, body[1:]):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(following, ast.Expr) and isinstance(following.value, ast.Constant)
                and isinstance(following.value.value, str)):
            docs[node.target.id] = " ".join(following.value.value.split())
    return docs


__all__ = ["LEGACY_ENV_FIELDS", "RUN_OWNED_ENV_FIELDS", "TrainConfig", "UPDATE_PRECISIONS", "field_docs", "option_fields", "resolve_update_precision"]
