"""Throughput benchmarks of the environment (used by ``colf-mb bench env``)."""

from __future__ import annotations

import time
from datetime import datetime, timezone

import torch

from physics.config import EnvConfig
from physics.env import TransportEnv
from physics.hardware import device_name  # noqa: F401  (re-exported: benchmarks name their device)


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize(device)


def _env_with_random_actions(num_envs: int, steps: int, device: str, seed: int, **cfg) -> tuple[TransportEnv, list[torch.Tensor]]:
    """A reset environment and 8 seeded random action tensors [N, 2, 3] in [-1, 1] to cycle through."""
    if num_envs < 1 or steps < 1:
        raise ValueError("num_envs and steps must be positive")
    env = TransportEnv(EnvConfig(num_envs=num_envs, device=device, seed=seed, **cfg))
    env.reset()
    gen = torch.Generator(device=device).manual_seed(seed)
    return env, [torch.rand(num_envs, 2, 3, generator=gen, device=device) * 2 - 1 for _ in range(8)]


def bench_env(num_envs: int, steps: int, device: str = "cpu", warmup: int = 20, bare: bool = False, seed: int = 0, **cfg) -> dict:
    """Time ``steps`` full environment steps (physics, observations, rewards, resets) with random
    actions, or with ``bare`` only the Newton substeps. Returns a JSON-ready dict."""
    env, actions = _env_with_random_actions(num_envs, steps, device, seed, **cfg)

    def one(i: int) -> None:
        if bare:
            env._commands_t.copy_(actions[i % 8])
            env.simulate()
        else:
            env.step(actions[i % 8])

    for i in range(warmup):
        one(i)
    _sync(device)
    start = time.perf_counter()
    for i in range(steps):
        one(i)
    _sync(device)
    wall = time.perf_counter() - start
    rate = num_envs * steps / wall
    return {
        "env_steps_per_s": rate,
        "sim_seconds_per_s": rate * env.dt,
        "num_envs": num_envs,
        "steps": steps,
        "device": device,
        "device_name": device_name(device),
        "mode": "bare_newton_step" if bare else "full_env_step",
        "solver": env.cfg.solver,
        "substeps": env.cfg.substeps,
        "collision_interval": env.cfg.collision_interval,
        "contact_capacity_per_env": env.contacts.rigid_contact_max / num_envs,
        "contact": env.cfg.contact,
        # what one CUDA graph replays: the whole step, or (bare) the physics substeps
        "cuda_graph": ("physics" if bare else "step") if env.cfg.cuda_graph and device.startswith("cuda") else "none",
        # on the CPU a Warp CPU graph replays the physics substeps (the task layer runs eagerly)
        "cpu_graph": "physics" if env._period.enabled and not device.startswith("cuda") else "none",
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d"),
        **_mujoco_options(env),
    }


def _mujoco_options(env: TransportEnv) -> dict:
    """MuJoCo's solver settings as the legged environment's model holds them (none for ``base``)."""
    mj_model = getattr(env.solver, "mj_model", None)
    if mj_model is None:
        return {}
    opt = mj_model.opt
    return {"mujoco_iterations": int(opt.iterations), "mujoco_ls_iterations": int(opt.ls_iterations),
            "mujoco_solver": {1: "cg", 2: "newton"}.get(int(opt.solver), f"mjtSolver {int(opt.solver)}"),
            "mujoco_jacobian": {0: "dense", 1: "sparse", 2: "auto"}[int(opt.jacobian)], "locomotion": env.cfg.locomotion,
            "mujoco_integrator": {0: "euler", 1: "rk4", 2: "implicit", 3: "implicitfast"}.get(int(opt.integrator), f"mjtIntegrator {int(opt.integrator)}"),
            # the model's size per environment: degrees of freedom and equality constraints of one world
            "mujoco_nv_per_env": _per_env(mj_model.nv, env), "mujoco_neq_per_env": _per_env(mj_model.neq, env)}


def _per_env(count: int, env: TransportEnv) -> float:
    """``count`` of the MuJoCo model per environment: MuJoCo's C library holds all environments tiled
    in one world; MuJoCo Warp's model is one world's, shared by all."""
    return count / env.num_envs if env.solver.use_mujoco_cpu else float(count)


def kernel_profile(num_envs: int, steps: int, device: str, warmup: int = 20, seed: int = 0, **cfg) -> dict:
    """Time every Warp kernel of ``steps`` full steps (uncaptured, so each launch is its own
    activity) with Warp's CUDA activity timing. Returns the total Warp kernel time per step and, per
    kernel name, ms per step, launches per step and share, largest first. Torch kernels (the
    scenario's sampler) are not Warp activities and are not listed: the difference between the
    step's wall time and the Warp total bounds them (with the launch gaps)."""
    import warp as wp

    if not device.startswith("cuda"):
        raise ValueError(f"kernel profiling uses Warp's CUDA activity timing: needs a CUDA device, got {device!r}")
    env, actions = _env_with_random_actions(num_envs, steps, device, seed, **{**cfg, "cuda_graph": False})
    for i in range(warmup):
        env.step(actions[i % 8])
    _sync(device)
    start = time.perf_counter()
    wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
    for i in range(steps):
        env.step(actions[i % 8])
    results = wp.timing_end()
    wall = time.perf_counter() - start
    per_name: dict[str, list[float]] = {}
    for r in results:
        per_name.setdefault(r.name, []).append(r.elapsed)
    total = sum(sum(v) for v in per_name.values())
    kernels = sorted(
        ({"kernel": name, "ms_per_step": sum(v) / steps, "launches_per_step": len(v) / steps, "share": sum(v) / total}
         for name, v in per_name.items()),
        key=lambda k: -k["ms_per_step"],
    )
    return {
        "num_envs": num_envs, "steps": steps, "device_name": device_name(device),
        "warp_kernel_ms_per_step": total / steps, "wall_ms_per_step_uncaptured": 1e3 * wall / steps,
        "warp_launches_per_step": sum(len(v) for v in per_name.values()) / steps, "kernels": kernels,
        "contact_capacity_per_env": env.contacts.rigid_contact_max / num_envs,
        "all_cuda_kernels": _cupti_kernels(env, actions, steps),
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d"),
    }


def _cupti_kernels(env, actions, steps: int) -> dict:
    """Every CUDA kernel of ``steps`` uncaptured steps, Warp's and torch's alike (torch's profiler
    records the process's kernels through CUPTI): device ms per step and launches per step by name,
    largest first, and their total. This is what shows the torch side (the scenario's sampler)."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CUDA]) as prof:
        for i in range(steps):
            env.step(actions[i % 8])
        torch.cuda.synchronize(env.device)
    per_name: dict[str, list[float]] = {}
    for e in prof.events():
        if getattr(e, "device_type", None) is not None and str(e.device_type).endswith("CUDA") and e.device_time > 0:
            per_name.setdefault(e.name, []).append(e.device_time / 1e3)  # us -> ms
    total = sum(sum(v) for v in per_name.values())
    kernels = sorted(({"kernel": name[:120], "ms_per_step": sum(v) / steps, "launches_per_step": len(v) / steps}
                      for name, v in per_name.items()), key=lambda k: -k["ms_per_step"])
    return {"ms_per_step": total / steps, "launches_per_step": sum(len(v) for v in per_name.values()) / steps,
            "kernels": kernels}


def _placed_env(solver: str, **cfg) -> TransportEnv:
    env = TransportEnv(EnvConfig(num_envs=1, solver=solver, episode_length_s=100.0, **cfg))
    env.reset_to(torch.tensor([[0.0, 0.0, 0.0]]), torch.tensor([[[-0.6, 0.0, 0.0], [-6.0, 6.0, 0.0]]]), torch.tensor([[[5.0, 5.0]]]))
    return env


def _run(env: TransportEnv, command, steps: int) -> None:
    a = torch.tensor(command, dtype=torch.float32, device=env.device).expand(env.num_envs, 2, 3)
    for _ in range(steps):
        env.step(a)


def solver_comparison(num_envs: int = 256, steps: int = 100) -> list[dict]:
    """Measurements behind the default solver: box-ground sliding (stopping distance against
    v^2 / (2 mu g)), a robot pushing the 11 kg box at 0.5 m/s (box speed reached), a 5 kg box
    given a 3 rad/s spin (residual spin after 1 s, which must be 0), and throughput."""
    from physics.config import SOLVERS

    rows = []
    for solver in SOLVERS:
        env = _placed_env(solver)
        env.body_q[0, 1, 0] = -6.0  # robot out of the way for the slide
        env.body_qd[0, 0, 0] = 1.0
        _run(env, [[0.0] * 3] * 2, 60)
        stop = float(env.object_pose[0, 0])
        expected = 1.0 / (2 * 0.5 * 9.81)
        env = _placed_env(solver)
        _run(env, [[0.5, 0.0, 0.0], [0.0, 0.0, 0.0]], 100)
        push_speed = float(env.object_velocity[0, 0])
        env = _placed_env(solver)
        env.set_box_params(mass=5.0)
        env.body_q[0, 1, 0] = -6.0
        env.body_qd[0, 0, 5] = 3.0
        _run(env, [[0.0] * 3] * 2, 50)
        spin = abs(float(env.object_velocity[0, 2]))
        speed = bench_env(num_envs, steps, solver=solver)["env_steps_per_s"]
        rows.append(
            {
                "solver": solver,
                "slide_stop_m": stop,
                "slide_stop_expected_m": expected,
                "slide_error_rel": abs(stop - expected) / expected,
                "push_box_speed_m_s": push_speed,
                "push_command_m_s": 0.5,
                "spin_after_1s_rad_s": spin,
                "env_steps_per_s": speed,
                "num_envs": num_envs,
            }
        )
    return rows
