"""On-policy runner: collects rollouts from a TransportEnv, updates MAPPO/CoLF, logs, checkpoints.

Everything stays on ``cfg.device``. The rollout loop has no host sync; statistics accumulate in
device tensors and are read once per ``log_interval`` iterations (one ``tolist``), and the update
syncs once per minibatch (NaN check, adaptive learning rate). With ``cfg.distributed`` the process
is one rank of a torchrun run; what the ranks share lives in :mod:`rl.distributed`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from datetime import datetime
from pathlib import Path

import torch

from rl import checkpoint as ckpt
from rl import run_folder
from rl.algorithm import MAPPO
from rl.checks import RolloutFiniteMonitor
from rl.config import TrainConfig
from rl.distributed import Local, ProcessGroup, check_launch, rank_seed, resolve_device
from rl.methods import get_method, resolve_ce_coef, select, source_dim
from rl.policy import command_bounds, command_scale, to_commands
from rl.storage import RolloutStorage

ROLES = ("leader", "follower", "critic")


def make_env(cfg: TrainConfig, seed: int):
    """The TransportEnv that ``cfg.env`` describes, its sampler seeded with ``seed``."""
    import dataclasses

    from physics import TransportEnv

    return TransportEnv(dataclasses.replace(cfg.env, seed=seed))


def default_run_name(cfg: TrainConfig) -> str:
    return f"{cfg.method}_seed{cfg.seed}_{datetime.now().strftime('%Y%m%d-%H%M%S')}"


class EpisodeStats:
    """Device-side sums of per-step reward terms and of finished episodes' returns."""

    def __init__(self, num_envs: int, device: torch.device):
        self.num_envs, self.device = num_envs, device
        self.running: dict[str, torch.Tensor] = {}
        self.sums: dict[str, torch.Tensor] = {}
        self.steps = 0

    @staticmethod
    def terms(reward: torch.Tensor, info: dict) -> dict[str, torch.Tensor]:
        """Per-environment [N] scalars to log: the mean reward and each reward term (per robot)."""
        out = {"reward_mean_over_robots": reward.mean(-1)}
        for name, value in info.get("terms", {}).items():
            if value.dim() == 2 and value.shape[1] == 2:
                out[f"{name}_leader"], out[f"{name}_follower"] = value[:, 0], value[:, 1]
            else:
                out[name] = value.reshape(value.shape[0], -1).mean(-1)
        return out

    def _add(self, name: str, value: torch.Tensor) -> None:
        if name not in self.sums:
            self.sums[name] = torch.zeros((), device=self.device)
        self.sums[name] += value

    def record(self, reward: torch.Tensor, info: dict, terminated: torch.Tensor, truncated: torch.Tensor,
               dt: float) -> None:
        done = terminated | truncated
        done_f = done.float()
        for name, value in self.terms(reward, info).items():
            self._add(f"step/{name}", value.mean())
            if name not in self.running:
                self.running[name] = torch.zeros(self.num_envs, device=self.device)
            self.running[name] += value
            self._add(f"episode/{name}", (self.running[name] * done_f).sum())
            self.running[name] *= 1.0 - done_f
        if "length_s" not in self.running:
            self.running["length_s"] = torch.zeros(self.num_envs, device=self.device)
        self.running["length_s"] += dt
        self._add("episode/length_s", (self.running["length_s"] * done_f).sum())
        self.running["length_s"] *= 1.0 - done_f
        self._add("count/episodes", done_f.sum())
        self._add("count/terminated", terminated.float().sum())
        self._add("count/truncated", (truncated & ~terminated).float().sum())
        self.steps += 1

    def read_and_reset(self, group: Local | None = None) -> dict[str, float]:
        """Means: per-step terms over steps, episode sums over finished episodes (one host sync);
        with ``group`` (:mod:`rl.distributed`) over all ranks' environments."""
        if not self.sums:
            return {}
        names = list(self.sums)
        stacked = torch.stack([self.sums[n] for n in names])
        ranks = 1
        if group is not None:
            stacked, ranks = group.sum(stacked), group.world_size
        values = dict(zip(names, stacked.tolist()))
        episodes = values["count/episodes"]
        out = {}
        for name, value in values.items():
            if name.startswith("step/"):
                out[name] = value / (max(self.steps, 1) * ranks)
            elif name.startswith("episode/") and episodes > 0:
                out[name] = value / episodes
            elif name.startswith("count/"):
                out[name] = value
        for tensor in self.sums.values():
            tensor.zero_()
        self.steps = 0
        return out


class Runner:
    """Trains one method on one environment; ``learn()`` runs until ``cfg.total_steps``.

    With ``cfg.distributed`` this process is one rank of a torchrun run (``group``: its
    :class:`rl.distributed.ProcessGroup`, joined from torchrun's environment when not given): it
    steps its own ``num_envs`` environments on ``cuda:<LOCAL_RANK>`` (or the CPU), ``total_steps``
    and ``env_steps`` count every rank's env-steps, and rank 0 alone writes the run folder and the
    console. ``env`` (tests) replaces the TransportEnv of this rank.
    """

    def __init__(self, cfg: TrainConfig, env=None, resume_payload: dict | None = None, group: Local | None = None):
        if cfg.distributed:
            group = group if group is not None else ProcessGroup.from_environment()
            device = resolve_device(cfg.device, group.local_rank, torch.cuda.device_count())
            if device != cfg.device:
                cfg = dataclasses.replace(cfg, device=device, env=dataclasses.replace(cfg.env, device=device))
            if device.startswith("cuda"):
                torch.cuda.set_device(device)
        else:
            check_launch()
            group = Local()
        cfg.validate()
        self.group = group
        self.run_dir = Path(cfg.out) / (cfg.run_name or default_run_name(cfg))
        if resume_payload is None and group.is_main:  # before the environment is built: refuse early
            run_folder.check_fresh(self.run_dir, cfg.overwrite)
        if resume_payload is not None and resume_payload.get("world_size", 1) != group.world_size:
            saved = resume_payload.get("world_size", 1)
            raise ValueError(f"resume must run on the world size the checkpoint was trained on ({saved} rank(s)), got "
                             f"{group.world_size}; " + (f"resume it with --distributed under torchrun, {saved} processes in all"
                                                        if saved > 1 else "resume it without torchrun and --distributed"))
        self.cfg = cfg
        self.spec = get_method(cfg.method)
        self.ce_coef = resolve_ce_coef(self.spec, cfg.ce_coef)
        self.device = torch.device(cfg.device)
        if cfg.torch_threads > 0:
            torch.set_num_threads(cfg.torch_threads)
        self.iteration, self.env_steps = 0, 0
        self.seed = rank_seed(cfg.seed, group.rank)  # the run's seed on rank 0
        torch.manual_seed(self.seed)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(self.seed)
        if resume_payload is not None:
            self.iteration, self.env_steps = resume_payload["iteration"], resume_payload["env_steps"]
        # A resumed run gets a fresh environment; a different seed keeps it from replaying the
        # initial states of the first segment.
        self.env = env if env is not None else make_env(cfg, seed=self.seed + self.iteration)
        if self.env.num_envs != cfg.num_envs:
            raise ValueError(f"environment has {self.env.num_envs} envs, config says {cfg.num_envs}")
        #: per-axis command of a unit action (TrainConfig.action_map='envelope'), or None: actions clipped to the limit
        scale = command_scale(cfg.action_map, self.env)
        self.command_scale = None if scale is None else torch.tensor(scale, device=self.device)
        self.sources = {"leader": self.spec.leader_obs, "follower": self.spec.follower_obs,
                        "critic": self.spec.critic_obs}
        self.input_dims = {role: source_dim(self.env.obs_dims, src) for role, src in self.sources.items()}
        self.model = ckpt.build_model(cfg, self.input_dims).to(self.device)
        self.algorithm = MAPPO(self.model, cfg, self.ce_coef, group,
                              action_bound=command_bounds(self.env.action_limit, self.command_scale)[0])
        self.storage = RolloutStorage(cfg.num_steps_per_env, cfg.num_envs, self.input_dims, device=self.device)
        self.monitor = RolloutFiniteMonitor(self.device)
        self.stats = EpisodeStats(cfg.num_envs, self.device)
        if resume_payload is not None:
            self._restore(resume_payload)
        else:
            if cfg.init_from:
                self._init_from(cfg.init_from)
            if cfg.overwrite and group.is_main:
                run_folder.clear(self.run_dir)
        group.broadcast_module(self.model)  # every rank starts from rank 0's parameters
        self.writer = None

    # --- checkpoints ---------------------------------------------------------------------------
    def state(self) -> dict:
        """The checkpoint payload (with several ranks a collective: it gathers their random states)."""
        rng = {"torch": torch.get_rng_state(), "generator": self.generator.get_state()}
        return {"format_version": ckpt.FORMAT_VERSION, "config": self.cfg.to_dict(), "method": self.cfg.method,
                "ce_coef": self.ce_coef, "input_dims": self.input_dims, "sources": self.sources,
                "action_limit": self.env.action_limit.detach().cpu().tolist(),
                "command_scale": None if self.command_scale is None else self.command_scale.tolist(), "dt": float(self.env.dt),
                "iteration": self.iteration, "env_steps": self.env_steps, "world_size": self.group.world_size,
                "update_precision": self.algorithm.update_precision,
                "model": self.model.state_dict(), "optimizer": self.algorithm.optimizer.state_dict(),
                "learning_rate": self.algorithm.learning_rate, "rng": rng,
                "rank_rng": self.group.gather_object(rng)}

    def _restore(self, payload: dict) -> None:
        ckpt.load_weights(self.model, payload["model"], payload)
        ckpt.load_weights(self.algorithm.optimizer, payload["optimizer"], payload, "optimizer state")
        self.algorithm.learning_rate = payload["learning_rate"]
        for group in self.algorithm.optimizer.param_groups:
            group["lr"] = payload["learning_rate"]
        rng = payload["rank_rng"][self.group.rank] if "rank_rng" in payload else payload["rng"]
        torch.set_rng_state(rng["torch"].cpu())
        self.generator.set_state(rng["generator"].cpu())

    def _init_from(self, source: str) -> None:
        """Start the networks from checkpoint ``source``'s weights (``TrainConfig.init_from``)."""
        from rl.policy import resolve_checkpoint

        path = resolve_checkpoint(source)
        payload = ckpt.load(path, device="cpu")
        method = payload.get("method")
        widened = method != self.cfg.method and payload.get("sources", {}).get("follower") != self.sources["follower"]
        if method != self.cfg.method and not (widened and payload.get("ce_coef", 0) == self.ce_coef):
            raise ValueError(f"init_from must be a checkpoint of the run's method {self.cfg.method!r}, got a {method!r} "
                             f"checkpoint ({path}); use --method {method} or another checkpoint")
        theirs, ours = list(payload.get("config", {}).get("hidden_dims", [])), list(self.cfg.hidden_dims)
        if theirs and theirs != ours:  # before the weights: load_weights would blame the file
            raise ValueError(f"init_from checkpoint {path} has hidden layers {theirs}, this run {ours}; fine-tuning keeps the "
                             f"network: give --hidden-dims {','.join(map(str, theirs))}")
        if not widened and payload.get("input_dims") != self.input_dims:
            raise ValueError(f"init_from checkpoint {path} has observation sizes {payload.get('input_dims')}, this run "
                             f"{self.input_dims}; fine-tune on an environment with the same observation groups")
        ckpt.load_weights(self.model, ckpt.widen_inputs(payload, self.sources, self.input_dims) if widened else payload["model"],
                          payload)
        if self._refit_obs_stats(payload):
            self.model.restart_normalizer_counts()
        if self.cfg.init_from_std > 0:
            with torch.no_grad():
                for actor in self.model.actors:
                    actor.log_std.fill_(math.log(self.cfg.init_from_std))

    def _refit_obs_stats(self, payload: dict) -> bool:
        """Whether an ``init_from`` start refits the observation statistics (``TrainConfig.init_from_obs_stats``)."""
        choice = self.cfg.init_from_obs_stats
        if choice != "auto":
            return choice == "refit"
        return ckpt.config_from_checkpoint(payload).env.robot != self.cfg.env.robot

    def save(self, final: bool = False) -> Path:
        """Write ``model_<iteration>.pt`` (and ``final.pt``) from rank 0; every rank must call it."""
        state = self.state()
        path = self.run_dir / "checkpoints" / ckpt.checkpoint_name(self.iteration)
        if self.group.is_main:
            ckpt.save_atomic(state, path)
            if final:
                ckpt.save_atomic(state, self.run_dir / "checkpoints" / "final.pt")
        return path

    @classmethod
    def resume(cls, path: str | Path, total_steps: int | None = None, device: str | None = None,
               progress: bool | None = None, env=None, distributed: bool = False,
               group: Local | None = None) -> "Runner":
        """Continue the run of checkpoint ``path`` (file or run folder) in its own folder.
        ``distributed``: one rank of a torchrun run; rank 0 reads the checkpoint and sends it to
        the others, and the world size must be the checkpoint's."""
        if distributed:
            group = group if group is not None else ProcessGroup.from_environment()
            payload = _load_on_main(group, path)
        else:
            payload = ckpt.load(path, device=device or "cpu", fallback=True)  # warns if it skips a corrupt latest checkpoint
        cfg = ckpt.config_from_checkpoint(payload)
        if total_steps is not None:
            cfg.total_steps = total_steps
        if device is None and distributed:  # each rank resolves it to its own GPU
            device = "cuda" if cfg.device.startswith("cuda") else "cpu"
        cfg = dataclasses.replace(cfg, distributed=distributed)
        if device is not None:
            cfg = dataclasses.replace(cfg, device=device, env=dataclasses.replace(cfg.env, device=device))
        if progress is not None:
            cfg.progress = progress
        run_dir = Path(payload["path"]).resolve().parent.parent
        cfg.out, cfg.run_name = str(run_dir.parent), run_dir.name
        return cls(cfg, env=env, resume_payload=payload, group=group)

    # --- rollout -------------------------------------------------------------------------------
    def inputs(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return {role: select(obs, src) for role, src in self.sources.items()}

    def _check_inputs(self, inputs: dict[str, torch.Tensor], step: int, prefix: str = "observation") -> None:
        for role, tensor in inputs.items():
            self.monitor.observe(f"{prefix} {self.sources[role]!r} ({role} input)", tensor, step)

    @torch.no_grad()
    def collect(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """Fill the storage with one rollout; returns the observation after its last step."""
        self.storage.clear()
        self.monitor.reset()
        for step in range(self.cfg.num_steps_per_env):
            inputs = self.inputs(obs)
            self._check_inputs(inputs, step)
            actions, log_probs = self.algorithm.act(inputs["leader"], inputs["follower"], self.generator)
            self.monitor.observe("sampled actions (policy output)", actions, step)
            values, values_normalized = self.algorithm.values(inputs["critic"])
            self.monitor.observe("critic value (critic output)", values, step)
            obs, reward, terminated, truncated, info = self.env.step(self.commands(actions))
            self.monitor.observe("reward", reward, step)
            final_critic = select(info["final_obs"], self.sources["critic"])
            self.monitor.observe(f"final observation {self.sources['critic']!r} (time-out bootstrap)",
                                 final_critic, step)
            bootstrap = self._bootstrap_values(truncated & ~terminated, final_critic)
            self.storage.add(inputs, actions, log_probs, values, values_normalized, reward,
                             terminated | truncated, bootstrap)
            self.stats.record(reward, info, terminated, truncated, float(self.env.dt))
        last_critic = select(obs, self.sources["critic"])
        self.monitor.observe(f"observation {self.sources['critic']!r} (critic input)", last_critic,
                             self.cfg.num_steps_per_env)
        self.storage.compute_returns(self.algorithm.values(last_critic)[0], self.cfg.gamma, self.cfg.gae_lambda)
        return obs

    def commands(self, actions: torch.Tensor) -> torch.Tensor:
        """The robots' commands for sampled actions [N, 2, 3] (``TrainConfig.action_map``); with ``clip`` the
        actions themselves, which the environment clips to its action limit."""
        if self.command_scale is None:
            return actions
        return to_commands(actions, self.env.action_limit, self.command_scale)

    def _bootstrap_values(self, timeout: torch.Tensor, final_critic: torch.Tensor) -> torch.Tensor:
        """V(final observation) [N] where an episode timed out, 0 elsewhere.

        On a GPU the critic runs on every row (no host sync in the rollout loop). On the CPU, where
        reading ``timeout`` costs nothing, it runs on the timed-out rows only: with 20 s episodes
        most steps have none, and the full pass was a quarter of the rollout's network time."""
        if self.device.type != "cpu":
            return torch.where(timeout, self.algorithm.values(final_critic)[0], 0.0)
        bootstrap = torch.zeros(timeout.shape, device=self.device)
        rows = timeout.nonzero().squeeze(-1)
        if rows.numel():
            bootstrap[rows] = self.algorithm.values(final_critic[rows])[0]
        return bootstrap

    def _randomize_episode_start(self) -> None:
        """Desynchronise time-outs: each env's step counter uniform in [0, max_episode_steps)."""
        counter = getattr(self.env, "episode_step", None)
        if counter is None:
            raise AttributeError("randomize_episode_start needs env.episode_step (per-env step counter); "
                                 "pass --no-randomize-episode-start for this environment")
        counter.copy_(torch.randint(0, int(self.env.max_episode_steps), counter.shape, device=counter.device,
                                    generator=self.generator))

    def _check_env_health(self) -> None:
        """Read the environment's own record once per rollout (one host sync): a non-finite physics
        state or a contact-buffer overflow. Its per-step check is off on a GPU (``env_check_nan``),
        and the environment resets a non-finite state, so without this read nothing would report it."""
        check = getattr(self.env, "check_health", None)
        if check is not None:
            check()

    def explained_variance(self) -> torch.Tensor:
        """1 - Var(returns - values) / Var(returns) over the rollout (all ranks')."""
        returns, values = self.storage.returns, self.storage.values
        _, std = self.group.mean_std(torch.stack([returns - values, returns], -1).flatten(0, 1))
        return 1.0 - std[0].square() / std[1].square().clamp(min=1e-8)

    # --- training loop -------------------------------------------------------------------------
    @property
    def steps_per_iteration(self) -> int:
        """Env-steps of one iteration, summed over ranks."""
        return self.cfg.num_envs * self.cfg.num_steps_per_env * self.group.world_size

    def update(self) -> dict[str, float]:
        """One PPO update on the stored rollout, then the running observation statistics (all
        ranks' rollouts); returns the update's mean losses and diagnostics."""
        losses = self.algorithm.update(self.storage, self.generator)
        # Statistics change only between iterations, so collection and update of one
        # rollout see the same normalised inputs (the PPO ratio starts at exactly 1).
        self.model.update_normalizers(*(self.storage.obs[role].flatten(0, 1) for role in ROLES),
                                      moments=self.group.moments)
        return losses

    def _out_of_time(self, deadline: float) -> bool:
        """Past ``deadline`` (``max_wall_s``); the ranks stop together, when the first of them is past it."""
        if deadline == float("inf"):
            return False
        return self.group.any(time.perf_counter() >= deadline)

    def _open_logs(self) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.run_dir.mkdir(parents=True, exist_ok=True)
        run_folder.tidy(self.run_dir, self.env_steps)  # dead writers' temporaries; log lines after a resumed checkpoint
        (self.run_dir / "config.json").write_text(json.dumps(self.cfg.to_dict(), indent=2) + "\n")
        # purge_step drops events a killed run wrote after its last checkpoint.
        self.writer = SummaryWriter(log_dir=str(self.run_dir), purge_step=self.env_steps or None)

    def learn(self) -> dict[str, float]:
        """Train until ``total_steps``; returns the last logged scalars."""
        from tqdm import tqdm

        cfg, main = self.cfg, self.group.is_main
        if main:
            self._open_logs()
        obs = self.env.reset()
        if cfg.randomize_episode_start:
            self._randomize_episode_start()
        target_iterations = -(-cfg.total_steps // self.steps_per_iteration)
        ranks = f", {self.group.world_size} ranks" if self.group.world_size > 1 else ""
        bar = tqdm(total=target_iterations * self.steps_per_iteration, initial=self.env_steps, unit="step",
                   unit_scale=True, disable=not (cfg.progress and main), desc=f"{cfg.method} seed {cfg.seed}{ranks}")
        logged: dict[str, float] = {}
        last_time, last_steps = time.perf_counter(), self.env_steps
        deadline = time.perf_counter() + cfg.max_wall_s if cfg.max_wall_s > 0 else float("inf")
        if main:  # cleared in the finally below; watchers (studies/select_checkpoints.py) wait while it is there
            run_folder.mark_training(self.run_dir)
        try:
            while self.iteration < target_iterations and not self._out_of_time(deadline):
                start = time.perf_counter()
                obs = self.collect(obs)
                self.monitor.raise_if_bad(self.iteration)
                self._check_env_health()
                explained_variance = self.explained_variance()
                collected = time.perf_counter()
                losses = self.update()
                self.iteration += 1
                self.env_steps += self.steps_per_iteration
                bar.update(self.steps_per_iteration)
                if main:
                    run_folder.refresh_training(self.run_dir)
                if self.iteration % cfg.log_interval == 0 or self.iteration == target_iterations:
                    now = time.perf_counter()
                    logged = self._log(losses, explained_variance, (now - last_time), self.env_steps - last_steps,
                                       collected - start, now - collected)
                    last_time, last_steps = now, self.env_steps
                    bar.set_postfix({"reward": f"{logged.get('step/reward_mean_over_robots', float('nan')):.3f}",
                                     "r_obj": f"{logged.get('step/r_obj', float('nan')):.3f}",
                                     "steps/s": f"{logged['perf/steps_per_s']:.0f}"})
                if self.iteration % cfg.save_interval == 0 and self.iteration < target_iterations:
                    self.save()
            self.save(final=True)
        finally:
            bar.close()
            if self.writer is not None:
                self.writer.close()
            if main:
                run_folder.clear_training(self.run_dir)
        return logged

    def _log(self, losses: dict[str, float], explained_variance: torch.Tensor, wall_s: float, steps: int,
             collect_s: float, update_s: float) -> dict[str, float]:
        """The logged scalars (all ranks': every rank calls this), written by rank 0."""
        scalars = self.stats.read_and_reset(self.group)
        scalars["value/explained_variance"] = float(explained_variance)
        for name, value in losses.items():
            group = "loss" if not name.startswith(("approx_kl", "clip_fraction", "grad_norm", "learning_rate")) \
                else "policy"
            scalars[f"{group}/{name}"] = value
        for robot, actor in zip(("leader", "follower"), self.model.actors):
            scalars[f"policy/std_{robot}"] = float(actor.log_std.detach().exp().mean())
        scalars["perf/steps_per_s"] = steps / max(wall_s, 1e-9)
        scalars["perf/collect_s"], scalars["perf/update_s"] = collect_s, update_s
        scalars["train/iteration"] = self.iteration
        if not self.group.is_main:
            return scalars
        for name, value in scalars.items():
            self.writer.add_scalar(name, value, self.env_steps)
        # the same scalars as JSON lines: learning curves without a TensorBoard reader
        with open(self.run_dir / "scalars.jsonl", "a") as f:
            f.write(json.dumps({"env_steps": self.env_steps, **scalars}) + "\n")
        return scalars


def _load_on_main(group: Local, path: str | Path) -> dict:
    """Rank 0 reads the checkpoint (to the CPU) and sends it to every rank; an unusable one raises
    the same error on every rank."""
    reply = None
    if group.is_main:
        try:
            reply = ("payload", ckpt.load(path, device="cpu", fallback=True))
        except (ValueError, OSError) as error:
            reply = ("error", error)
    kind, value = group.broadcast_object(reply)
    if kind == "error":
        raise value
    return value
