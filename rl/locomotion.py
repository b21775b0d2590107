"""PPO for the legged robot's learned locomotion (:mod:`physics.locomotion`): ``colf-mb train-locomotion``.

rsl_rl's PPO as legged_gym runs it (Rudin et al. 2022): one Gaussian actor and a critic, ELU MLPs,
state-independent log-std, GAE, clipped surrogate and value losses, KL-adaptive learning rate,
time-outs bootstrapped with V(final observation). The exported policy (:func:`export_policy`) is a
plain ``.npz`` of the actor's weights and the task constants it was trained with; the physics layer
runs it without torch (:class:`physics.locomotion_policy.LocomotionPolicy`).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from physics.config import check_device
from physics.locomotion import LocomotionTask, LocomotionTaskConfig
from physics.locomotion_policy import ACTION_DIM, OBS_DIM, read_policy
from rl.checks import raise_if_nonfinite
from rl.networks import gaussian_entropy, gaussian_log_prob, mlp
from rl.storage import compute_gae


@dataclass
class LocomotionTrainConfig:
    """``colf-mb train-locomotion``: every field is an option, its docstring the help."""

    num_envs: int = 256
    """Parallel robots."""
    total_steps: int = 2_000_000
    """Env-steps to train (robots x policy steps)."""
    time_budget_s: float = 0.0
    """Stop after this many seconds of training (0: no limit); the run is saved either way."""
    device: str = ""
    """Torch and Warp device: ``cpu`` (MuJoCo C) or ``cuda:0`` (MuJoCo Warp); empty: ``cpu`` for a new
    run, and with --resume the device the run trained on."""
    seed: int = 0
    """Seeds the task (commands, randomisation) and the networks."""
    steps_per_env: int = 24
    """Rollout length per iteration (legged_gym: 24)."""
    epochs: int = 5
    """Passes over each rollout per update."""
    mini_batches: int = 4
    """Minibatches per epoch."""
    lr: float = 1.0e-3
    """Initial Adam learning rate (then adapted to desired_kl)."""
    desired_kl: float = 0.01
    """Target KL for the adaptive learning rate."""
    gamma: float = 0.99
    """Discount per policy step."""
    lam: float = 0.95
    """GAE lambda."""
    clip: float = 0.2
    """PPO ratio clip and value-change clip."""
    value_coef: float = 1.0
    """Weight of the value loss."""
    entropy_coef: float = 0.01
    """Weight of the entropy bonus."""
    max_grad_norm: float = 1.0
    """Gradient-norm clip."""
    init_std: float = 1.0
    """Initial action standard deviation (actions are scaled by action_scale = 0.25 rad)."""
    hidden_dims: str = "256,128,64"
    """Actor and critic widths (ELU)."""
    push_speed: float = 0.5
    """[m/s] random pushes (physics.locomotion.LocomotionTaskConfig.push_speed; 0: none)."""
    load_prob: float = 0.5
    """Probability per command of a horizontal load on the trunk against the commanded motion, as a
    pushed box's friction (physics.locomotion.LocomotionTaskConfig.load_prob; 0: none)."""
    turn_prob: float = 0.0
    """Probability per non-zero command that it is a turn in place (vx = vy = 0;
    physics.locomotion.LocomotionTaskConfig.turn_prob; 0: commands uniform in the whole box, as legged_gym)."""
    load_max: float = 60.0
    """[N] that load is uniform in [0, load_max] (the 11 kg box's friction at mu 0.5 is 54 N)."""
    error_memory_s: float = 0.0
    """[s] time constant of a velocity-error memory in the observation (3 more inputs: a leaky integral of
    command minus velocity, from which the policy can tell a load; physics.locomotion.LocomotionTaskConfig.
    error_memory_s; 0: none). An --init-policy without it starts with zero weights on those inputs."""
    tracking_sigma: float = 0.25
    """[(m/s)^2, (rad/s)^2] width of the velocity-tracking rewards exp(-err^2 / sigma)
    (physics.locomotion.LocomotionTaskConfig.tracking_sigma; legged_gym's 0.25). Smaller penalises a
    steady error more: at 0.25 a 0.07 m/s overshoot keeps 98 % of the reward, at 0.05 it keeps 91 %."""
    critic_warmup: int = 20
    """With --init-policy: iterations at the start that train the critic only (the loaded actor is
    kept), so that the first policy updates see a fitted value function."""
    out: str = "runs/locomotion"
    """Run folder: checkpoint, exported policy, curves."""
    resume: str = ""
    """A run's checkpoint.pt to continue: its configuration, network, optimiser and step count; this
    invocation's total_steps (the run's total), time_budget_s, device (if given), progress and torch_threads
    apply, and the run's folder is written (curves appended)."""
    init_policy: str = ""
    """An exported policy.npz whose actor starts this run (a fresh critic, optimiser and step count; the
    widths must match hidden_dims). Set init_std near that run's last action_std (its curves), e.g. 0.4, and
    lr low, e.g. 1e-4: Adam's first steps move every actor weight by about lr, and at 1e-3 the first
    update after the critic warm-up had a KL of 14 (docs/physics.md, "Learned locomotion")."""
    torch_threads: int = 0
    """torch CPU threads (0: torch's default)."""
    progress: bool = True

    def validate(self) -> None:
        for name in ("num_envs", "total_steps", "steps_per_env", "epochs", "mini_batches"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if (self.num_envs * self.steps_per_env) % self.mini_batches:
            raise ValueError(f"num_envs x steps_per_env ({self.num_envs * self.steps_per_env}) must divide into "
                             f"mini_batches={self.mini_batches}")
        for name, lo, hi in (("lr", 0.0, math.inf), ("gamma", 0.0, 1.0), ("lam", 0.0, 1.0), ("clip", 0.0, 1.0),
                             ("init_std", 0.0, math.inf), ("desired_kl", 0.0, math.inf), ("max_grad_norm", 0.0, math.inf)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and lo < v <= hi):
                raise ValueError(f"{name} must be a number in ({lo:g}, {hi:g}], got {v!r}")
        for name in ("load_prob", "turn_prob"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ValueError(f"{name} must be a number in [0, 1], got {v!r}")
        if not (isinstance(self.tracking_sigma, (int, float)) and math.isfinite(self.tracking_sigma)
                and self.tracking_sigma > 0):
            raise ValueError(f"tracking_sigma must be a finite number > 0, got {self.tracking_sigma!r}")
        if not isinstance(self.critic_warmup, int) or self.critic_warmup < 0:
            raise ValueError(f"critic_warmup must be an integer >= 0, got {self.critic_warmup!r}")
        for name in ("value_coef", "entropy_coef", "push_speed", "load_max", "error_memory_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if not isinstance(self.torch_threads, int) or self.torch_threads < 0:
            raise ValueError(f"torch_threads must be an integer >= 0 (0: torch's default), got {self.torch_threads!r}")
        if self.init_policy and self.resume:
            raise ValueError("give --init-policy or --resume, not both (--resume continues a run with its own network)")
        if self.init_policy and not Path(self.init_policy).is_file():
            raise ValueError(f"--init-policy {self.init_policy!r} does not exist; give the policy.npz "
                             "of a train-locomotion run folder")
        if self.time_budget_s < 0:
            raise ValueError(f"time_budget_s must be >= 0, got {self.time_budget_s!r}")
        self.widths()

    def widths(self) -> tuple[int, ...]:
        try:
            w = tuple(int(p) for p in self.hidden_dims.split(",") if p.strip())
        except ValueError:
            raise ValueError(f"hidden_dims must be comma-separated positive integers, got {self.hidden_dims!r}") from None
        if not w or min(w) < 1:
            raise ValueError(f"hidden_dims must be comma-separated positive integers, got {self.hidden_dims!r}")
        return w


class LocomotionActorCritic(nn.Module):
    def __init__(self, widths: tuple[int, ...], init_std: float = 1.0, obs_dim: int = OBS_DIM):
        super().__init__()
        self.actor = mlp(obs_dim, widths, ACTION_DIM, nn.ELU)
        self.critic = mlp(obs_dim, widths, 1, nn.ELU)
        self.log_std = nn.Parameter(torch.full((ACTION_DIM,), math.log(init_std)))

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(obs).squeeze(-1)


class LocomotionPPO:
    """Rollout, GAE and update (module docstring)."""

    def __init__(self, cfg: LocomotionTrainConfig, task: LocomotionTask):
        cfg.validate()
        self.cfg, self.task = cfg, task
        self.device = task.tdevice
        torch.manual_seed(cfg.seed)
        self.net = LocomotionActorCritic(cfg.widths(), cfg.init_std, task.cfg.obs_dim).to(self.device)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=cfg.lr)
        self.lr = cfg.lr
        self.generator = torch.Generator(device=self.device).manual_seed(cfg.seed + 1)
        self.env_steps = 0
        self.iteration = 0
        T, N = cfg.steps_per_env, task.num_envs
        z = lambda *s, **k: torch.zeros(*s, device=self.device, **k)  # noqa: E731
        self.buf = {"obs": z(T, N, task.cfg.obs_dim), "actions": z(T, N, ACTION_DIM), "log_probs": z(T, N), "values": z(T, N),
                    "means": z(T, N, ACTION_DIM), "rewards": z(T, N), "dones": z(T, N, dtype=torch.bool), "bootstrap": z(T, N)}
        self.obs = task.reset()

    @torch.no_grad()
    def collect(self) -> dict[str, float]:
        T = self.cfg.steps_per_env
        self.old_log_std = self.net.log_std.detach().clone()
        stats = {"reward": 0.0, "falls": 0.0, "episodes": 0.0, "vel_err": 0.0}
        terms_sum: dict[str, float] = {}
        for t in range(T):
            mean = self.net.actor(self.obs)
            std = self.net.log_std.exp()
            action = mean + std * torch.randn(mean.shape, generator=self.generator, device=self.device)
            value = self.net.value(self.obs)
            next_obs, reward, terminated, truncated, info = self.task.step(action)
            b = self.buf
            b["obs"][t], b["actions"][t], b["values"][t], b["rewards"][t] = self.obs, action, value, reward
            b["means"][t] = mean
            b["log_probs"][t] = gaussian_log_prob(action, mean, self.net.log_std.expand_as(mean))
            b["dones"][t] = terminated | truncated
            b["bootstrap"][t] = torch.where(truncated, self.net.value(info["terminal_obs"]), torch.zeros_like(value))
            self.obs = next_obs
            stats["reward"] += float(reward.mean())
            stats["falls"] += float(terminated.sum())
            stats["episodes"] += float((terminated | truncated).sum())
            stats["vel_err"] += float((info["velocity"] - info["commands"]).abs().mean())
            for k, v in info["terms"].items():
                terms_sum[k] = terms_sum.get(k, 0.0) + float(v.mean())
        raise_if_nonfinite({"reward sum": float(self.buf["rewards"].sum()), "action sum": float(self.buf["actions"].sum())},
                           f"locomotion rollout, iteration {self.iteration + 1}")
        self.last_values = self.net.value(self.obs)
        out = {"reward_per_step": stats["reward"] / T, "falls": stats["falls"], "episodes_ended": stats["episodes"],
               "abs_velocity_error": stats["vel_err"] / T}
        out.update({f"r_{k}": v / T for k, v in terms_sum.items()})
        return out

    def update(self, critic_only: bool = False) -> dict[str, float]:
        """One PPO update on the last rollout; ``critic_only``: the value loss alone (the actor and its
        log-std untouched, the learning rate not adapted)."""
        cfg, b = self.cfg, self.buf
        adv, returns = compute_gae(b["rewards"].unsqueeze(-1), b["values"], b["dones"], b["bootstrap"],
                                   self.last_values, cfg.gamma, cfg.lam)
        adv = adv.squeeze(-1)
        flat = {k: v.reshape(-1, *v.shape[2:]) for k, v in b.items()}
        flat["adv"], flat["returns"] = adv.reshape(-1), returns.reshape(-1)
        n = flat["adv"].shape[0]
        size = n // cfg.mini_batches
        log = {"policy_loss": 0.0, "value_loss": 0.0, "kl": 0.0}
        count = 0
        for _ in range(cfg.epochs):
            order = torch.randperm(n, generator=self.generator, device=self.device)
            for m in range(cfg.mini_batches):
                idx = order[m * size:(m + 1) * size]
                obs, act = flat["obs"][idx], flat["actions"][idx]
                a = flat["adv"][idx]
                a = (a - a.mean()) / (a.std() + 1e-8)
                mean = self.net.actor(obs)
                log_std = self.net.log_std.expand_as(mean)
                logp = gaussian_log_prob(act, mean, log_std)
                with torch.no_grad():  # KL(behaviour Gaussian || current one), summed over actions (rsl_rl)
                    so, sn = self.old_log_std, self.net.log_std
                    kl = (sn - so + (torch.exp(2 * so) + (flat["means"][idx] - mean).square())
                          / (2 * torch.exp(2 * sn)) - 0.5).sum(-1).mean()
                ratio = torch.exp(logp - flat["log_probs"][idx])
                policy_loss = -torch.min(ratio * a, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * a).mean()
                v = self.net.value(obs)
                v_old = flat["values"][idx]
                v_clip = v_old + (v - v_old).clamp(-cfg.clip, cfg.clip)
                ret = flat["returns"][idx]
                value_loss = torch.max((v - ret).square(), (v_clip - ret).square()).mean()
                entropy = gaussian_entropy(self.net.log_std).mean()
                loss = cfg.value_coef * value_loss if critic_only else \
                    policy_loss + cfg.value_coef * value_loss - cfg.entropy_coef * entropy
                raise_if_nonfinite({"loss": float(loss.detach())}, f"locomotion update, iteration {self.iteration + 1}")
                self.opt.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(self.net.parameters(), cfg.max_grad_norm)
                self.opt.step()
                kl_v = float(kl)
                if not critic_only:  # the warm-up leaves the learning rate as it is
                    if kl_v > 2.0 * cfg.desired_kl:
                        self.lr = max(1e-5, self.lr / 1.5)
                    elif kl_v < 0.5 * cfg.desired_kl:
                        self.lr = min(1e-2, self.lr * 1.5)
                for g in self.opt.param_groups:
                    g["lr"] = self.lr
                log["policy_loss"] += float(policy_loss.detach())
                log["value_loss"] += float(value_loss.detach())
                log["kl"] += kl_v
                count += 1
        out = {k: v / count for k, v in log.items()}
        out["lr"] = self.lr
        out["action_std"] = float(self.net.log_std.detach().exp().mean())
        return out

    def state(self) -> dict:
        return {"net": self.net.state_dict(), "opt": self.opt.state_dict(), "lr": self.lr, "env_steps": self.env_steps,
                "iteration": self.iteration, "train_config": asdict(self.cfg), "task_config": asdict(self.task.cfg)}


def export_policy(ppo: LocomotionPPO, path: str | Path) -> Path:
    """Write the actor as ``.npz``: ``w{i}``, ``b{i}`` per layer (ELU between layers, linear output) and
    the task constants the physics layer needs to run it the way it was trained."""
    cfg = ppo.task.cfg
    arrays = {}
    linears = [m for m in ppo.net.actor if isinstance(m, nn.Linear)]
    for i, layer in enumerate(linears):
        arrays[f"w{i}"] = layer.weight.detach().cpu().numpy().astype(np.float32)
        arrays[f"b{i}"] = layer.bias.detach().cpu().numpy().astype(np.float32)
    meta = {"layers": len(linears), "activation": "elu", "obs_dim": cfg.obs_dim, "error_memory_s": cfg.error_memory_s,
            "action_dim": ACTION_DIM,
            "action_scale": cfg.action_scale, "kp": cfg.kp, "kd": cfg.kd, "decimation": cfg.decimation,
            "sim_dt": cfg.sim_dt, "command_range": list(cfg.command_range), "env_steps": ppo.env_steps}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, meta=json.dumps(meta), **arrays)
    return path


def load_actor(ppo: LocomotionPPO, path: str | Path) -> None:
    """Copy the actor weights of an exported ``policy.npz`` (:func:`export_policy`, read and checked by
    :func:`physics.locomotion_policy.read_policy`) into ``ppo``'s actor. A policy without the error
    memory loads into an actor with it: the memory's inputs get zero weights, so the actor acts as the
    loaded one did until training moves them. The reverse (dropping inputs a policy uses) is refused."""
    path = Path(path)
    meta, weights = read_policy(path, "--init-policy")
    linears = [m for m in ppo.net.actor if isinstance(m, nn.Linear)]
    obs_dim = linears[0].weight.shape[1]
    if meta["obs_dim"] != obs_dim:
        if meta["obs_dim"] > obs_dim:
            raise ValueError(f"--init-policy {str(path)!r} observes the error memory (error_memory_s="
                             f"{meta['error_memory_s']:g} s, {meta['obs_dim']} inputs); give --error-memory-s > 0 "
                             f"(this run has {obs_dim} inputs)")
        w0, b0 = weights[0]
        weights = [(np.concatenate([w0, np.zeros((w0.shape[0], obs_dim - w0.shape[1]), np.float32)], 1), b0), *weights[1:]]
    shapes = [tuple(layer.weight.shape) for layer in linears]
    if [w.shape for w, _ in weights] != shapes:
        raise ValueError(f"--init-policy {str(path)!r} has layers {[w.shape for w, _ in weights]}, "
                         f"this run's actor {shapes} (hidden_dims={ppo.cfg.hidden_dims!r})")
    with torch.no_grad():
        for layer, (w, b) in zip(linears, weights):
            layer.weight.copy_(torch.as_tensor(w))
            layer.bias.copy_(torch.as_tensor(b))


def train_locomotion(cfg: LocomotionTrainConfig, task_cfg: LocomotionTaskConfig | None = None) -> dict:
    """Train, save ``checkpoint.pt``, ``policy.npz``, ``curves.jsonl`` and ``curves.png`` in ``cfg.out``;
    return the summary (also ``summary.json``)."""
    cfg.validate()
    payload = None
    if cfg.resume:
        payload, cfg, task_cfg = _resumed(cfg)
    elif not cfg.device:
        cfg = replace(cfg, device="cpu")
    else:
        check_device(cfg.device)
    if cfg.torch_threads:
        torch.set_num_threads(cfg.torch_threads)
    task_cfg = task_cfg or LocomotionTaskConfig(num_envs=cfg.num_envs, device=cfg.device, seed=cfg.seed,
                                                push_speed=cfg.push_speed, load_prob=cfg.load_prob, turn_prob=cfg.turn_prob,
                                                load_range=(0.0, cfg.load_max), error_memory_s=cfg.error_memory_s,
                                                tracking_sigma=cfg.tracking_sigma)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    t_build = time.time()
    task = LocomotionTask(task_cfg)
    ppo = LocomotionPPO(cfg, task)
    if payload is not None:
        ppo.net.load_state_dict(payload["net"])
        ppo.opt.load_state_dict(payload["opt"])
        ppo.lr, ppo.env_steps, ppo.iteration = payload["lr"], payload["env_steps"], payload["iteration"]
        for g in ppo.opt.param_groups:
            g["lr"] = ppo.lr
    if cfg.init_policy:
        load_actor(ppo, cfg.init_policy)
    build_s = time.time() - t_build
    from tqdm import tqdm

    per_iter = cfg.num_envs * cfg.steps_per_env
    first = ppo.iteration
    iterations = max(0, math.ceil((cfg.total_steps - ppo.env_steps) / per_iter)) if payload is not None \
        else max(1, math.ceil(cfg.total_steps / per_iter))
    curves = out / "curves.jsonl"
    if payload is None:
        curves.write_text("")
    t0 = time.time()
    wall_before = 0.0
    if payload is not None:  # training seconds so far (checkpoints before resume existed: the last curve row's)
        done = [json.loads(line) for line in curves.read_text().splitlines() if line.strip()] if curves.is_file() else []
        wall_before = float(payload.get("wall_s", done[-1]["wall_s"] if done else 0.0))
    bar = tqdm(total=iterations * per_iter, unit="step", unit_scale=True, disable=not cfg.progress, desc="locomotion")
    rows = []
    for it in range(first, first + iterations):
        roll = ppo.collect()
        warmup = bool(cfg.init_policy) and it - first < cfg.critic_warmup
        upd = ppo.update(critic_only=warmup) | {"critic_only": warmup}
        ppo.env_steps += per_iter
        ppo.iteration = it + 1
        row = {"iteration": it + 1, "env_steps": ppo.env_steps, "wall_s": round(wall_before + time.time() - t0, 2), **roll, **upd}
        rows.append(row)
        with curves.open("a") as f:
            f.write(json.dumps(row) + "\n")
        bar.update(per_iter)
        bar.set_postfix(r=f"{roll['reward_per_step']:.3f}", err=f"{roll['abs_velocity_error']:.2f}", falls=int(roll["falls"]))
        if cfg.time_budget_s and time.time() - t0 >= cfg.time_budget_s:
            break
    bar.close()
    train_s = time.time() - t0
    torch.save(ppo.state() | {"wall_s": wall_before + train_s}, out / "checkpoint.pt")
    export_policy(ppo, out / "policy.npz")
    summary = {"env_steps": ppo.env_steps, "iterations": ppo.iteration, "train_s": round(wall_before + train_s, 1),
               "build_s": round(build_s, 1), "env_steps_per_s": round(len(rows) * per_iter / max(train_s, 1e-9), 1),
               "final": rows[-1], "device": cfg.device, "config": asdict(cfg)}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    _plot([json.loads(line) for line in curves.read_text().splitlines() if line.strip()], out / "curves.png")
    return summary


def _resumed(cfg: LocomotionTrainConfig):
    """(checkpoint payload, the run's configuration with this invocation's overrides, its task configuration)."""
    path = Path(cfg.resume)
    allowed = ("total_steps", "time_budget_s", "device", "progress", "torch_threads")
    default = LocomotionTrainConfig()
    changed = [f.name for f in fields(cfg) if f.name not in (*allowed, "resume") and getattr(cfg, f.name) != getattr(default, f.name)]
    if changed:  # e.g. --out: the resumed run writes into its own folder
        name = lambda k: "--" + k.replace("_", "-")  # noqa: E731
        raise ValueError(f"--resume keeps the run's saved configuration and folder ({str(path.parent)!r}); cannot change "
                         f"{', '.join(map(name, changed))} (allowed: {', '.join(map(name, allowed))})")
    if not path.is_file():
        raise ValueError(f"--resume {str(path)!r} does not exist; give a run's checkpoint.pt")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
        saved, task = payload["train_config"], payload["task_config"]
    except Exception as error:  # noqa: BLE001 - any unreadable file is the same user error
        raise ValueError(f"--resume {str(path)!r} is not a train-locomotion checkpoint ({type(error).__name__}: {error})") from None
    keep = {k: getattr(cfg, k) for k in allowed}
    if not keep["device"]:  # not given: where the run trained (a 8,192-robot GPU run moved to a 2-core CPU runs out of memory)
        keep["device"] = saved.get("device") or "cpu"
        if keep["device"].startswith("cuda") and not torch.cuda.is_available():
            raise ValueError(f"--resume: the run in {str(path.parent)!r} trained on {keep['device']} and this machine has no "
                             "CUDA device; give --device cpu to continue it on the CPU")
        check_device(keep["device"], name="the resumed run's device", hint="give --device")
    run_cfg = LocomotionTrainConfig(**(saved | keep | {"out": str(path.parent), "resume": str(path), "init_policy": ""}))
    run_cfg.validate()
    if payload["env_steps"] >= run_cfg.total_steps:
        raise ValueError(f"the run in {str(path.parent)!r} already has {payload['env_steps']} env-steps; "
                         f"give --total-steps above that (got {run_cfg.total_steps})")
    task_cfg = LocomotionTaskConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in task.items()} | {"device": run_cfg.device})
    return payload, run_cfg, task_cfg


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["env_steps"] / 1e6 for r in rows]
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.2))
    ax[0].plot(x, [r["reward_per_step"] for r in rows])
    ax[0].set_ylabel("reward per step")
    ax[1].plot(x, [r["abs_velocity_error"] for r in rows])
    ax[1].set_ylabel("mean |velocity - command| (m/s, rad/s)")
    ax[2].plot(x, [r["falls"] for r in rows])
    ax[2].set_ylabel("falls per iteration")
    for a in ax:
        a.set_xlabel("env-steps (M)")
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
