"""CPU/GPU agreement and CUDA-graph equivalence (run on a GPU host; skipped without CUDA).

The CPU/GPU comparison uses Warp's run-to-run deterministic mode (uncaptured: that mode cannot be
captured). The captured step cannot use it, so the graph-versus-uncaptured comparison is held to
the GPU's own run-to-run spread: two uncaptured runs differ by the order of atomic contact-force sums."""

import pytest
import torch

from physics import EnvConfig, TransportEnv

cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


def pushing_rollout(device: str, steps: int = 50, **cfg) -> torch.Tensor:
    """1 s of two robots pushing the box from fixed poses with a fixed command sequence."""
    env = TransportEnv(EnvConfig(num_envs=4, device=device, scenario="one_goal", episode_length_s=10.0, **cfg))
    obj = torch.tensor([[0.0, 0.0, 0.0]]).expand(4, 3)
    robots = torch.tensor([[[-0.62, 0.25, 0.0], [-0.62, -0.25, 0.1]]]).expand(4, 2, 3)  # 0.2 m apart, clear of the box
    goals = torch.tensor([[[3.0, 0.0]]]).expand(4, 1, 2)
    env.reset_to(obj.to(device), robots.to(device), goals.to(device))
    gen = torch.Generator().manual_seed(0)
    commands = torch.rand(steps, 4, 2, 3, generator=gen) * torch.tensor([0.8, 0.2, 0.3]) + torch.tensor([0.2, -0.1, -0.15])
    return _poses(env, commands, device)


def _poses(env, commands: torch.Tensor, device: str) -> torch.Tensor:
    """Box and robot poses [steps, 4, 9] of ``env`` stepped through ``commands`` [steps, 4, 2, 3]."""
    poses = []
    for k in range(commands.shape[0]):
        _, _, terminated, _, _ = env.step(commands[k].to(device))
        assert not terminated.any(), f"an episode ended at step {k} (the comparison needs unbroken episodes)"
        poses.append(torch.cat([env.object_pose, env.robot_pose.reshape(4, 6)], -1).cpu())
    return torch.stack(poses)


@cuda
def test_cpu_and_gpu_give_the_same_trajectory():
    cpu = pushing_rollout("cpu")
    gpu = pushing_rollout("cuda:0", deterministic=True, cuda_graph=False)
    assert cpu[-1, :, 0].min() > 0.3  # the box was pushed
    err = (cpu - gpu).abs().amax(dim=(1, 2))
    assert torch.allclose(cpu, gpu, atol=5e-3), f"max |cpu - gpu| per step: {err.tolist()}"


def _capture_gap(rollout) -> tuple[torch.Tensor, float, float]:
    """``rollout`` on CUDA captured and twice uncaptured: the captured poses, the largest
    captured-vs-uncaptured difference and the uncaptured run-to-run spread."""
    captured = rollout("cuda:0", cuda_graph=True)
    plain = rollout("cuda:0", cuda_graph=False)
    plain_again = rollout("cuda:0", cuda_graph=False)
    return captured, (captured - plain).abs().max().item(), (plain - plain_again).abs().max().item()


@cuda
def test_graph_captured_step_equals_uncaptured_step():
    captured, diff, spread = _capture_gap(pushing_rollout)
    assert captured[-1, :, 0].min() > 0.3  # the box was pushed
    assert diff <= max(10 * spread, 1e-4), f"captured vs uncaptured {diff:.2e} m, uncaptured run-to-run {spread:.2e} m"


@cuda
def test_graph_step_resets_by_mask_and_reports_nonfinite_actions():
    """Inside the captured step: time-outs reset (random re-draws from the registered generator),
    and a NaN action becomes a zero command that the deferred check reports."""
    env = TransportEnv(EnvConfig(num_envs=64, device="cuda:0", episode_length_s=0.1, nan_check_interval=3))
    env.reset()
    zeros = torch.zeros(64, 2, 3, device="cuda:0")
    starts = []
    for _ in range(2):
        for k in range(5):
            obs, reward, terminated, truncated, info = env.step(zeros)
        assert bool(truncated.all()) and int(env.episode_step.max()) == 0
        starts.append(env.object_pose.clone())
    assert not torch.allclose(starts[0], starts[1])  # each reset drew new initial states
    bad = zeros.clone()
    bad[5, 1, 0] = float("nan")
    with pytest.raises(ValueError, match=r"environments \[5\]; they were replaced by zero commands"):
        for _ in range(3):
            env.step(bad)
    assert torch.isfinite(env.body_q).all()


@cuda
def test_kernel_profile_lists_the_task_kernels_and_the_physics():
    from physics.bench import kernel_profile

    p = kernel_profile(256, 5, "cuda:0", warmup=3)
    names = " ".join(k["kernel"] for k in p["kernels"])
    for kernel in ("evaluate_step", "observe_envs", "prepare_commands", "write_reset_state"):
        assert kernel in names, kernel
    assert p["warp_kernel_ms_per_step"] > 0 and abs(sum(k["share"] for k in p["kernels"]) - 1.0) < 1e-6
    observe = next(k for k in p["kernels"] if "observe_envs" in k["kernel"])
    assert observe["launches_per_step"] == 2.0  # final and post-reset observations
    # CUPTI's list holds the Warp kernels too, and the torch ones (the sampler) besides
    every = p["all_cuda_kernels"]
    every_names = " ".join(k["kernel"] for k in every["kernels"])
    assert "observe_envs" in every_names and every["launches_per_step"] > p["warp_launches_per_step"]
    assert "at::native" in every_names and every["ms_per_step"] > 0  # torch's own kernels are listed


@cuda
def test_every_registered_scenario_resets_inside_the_captured_step():
    """A sampler that makes a host tensor in the step cannot be captured (it would also be a
    blocking copy every step): each registered scenario, the real-world counterparts included,
    steps through time-outs and resets inside the step's CUDA graph."""
    from colf_mb.scenarios import register_real_world

    register_real_world()  # the real-world counterparts too
    from physics.scenarios import scenario_names

    for name in scenario_names():
        env = TransportEnv(EnvConfig(num_envs=8, device="cuda:0", scenario=name, episode_length_s=0.06))
        env.reset()
        zeros = torch.zeros(8, 2, 3, device="cuda:0")
        for _ in range(5):  # 3 steps an episode: the graph is captured and replays resets
            _, _, _, truncated, _ = env.step(zeros)
        assert env._graph_step is not None, name
        assert torch.isfinite(env.body_q).all(), name


@cuda
def test_train_distributed_runs_on_cuda_under_torchrun(tmp_path):
    """The NCCL path of colf-mb train --distributed (tests/test_rl_distributed.py holds the CPU ranks
    to one-rank training): one rank per GPU, up to 2."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from rl import checkpoint as ckpt

    ranks = min(2, torch.cuda.device_count())
    command = [sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={ranks}", "-m", "colf_mb",
               "train", "--distributed", "--device", "cuda", "--num-envs", "64", "--num-steps-per-env", "8",
               "--total-steps", str(ranks * 64 * 8 * 2), "--hidden-dims", "32,32", "--no-progress", "--out", str(tmp_path),
               "--run-name", "nccl"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, env=dict(os.environ),
                            cwd=Path(__file__).resolve().parent.parent)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads(next(line for line in result.stdout.splitlines() if line.startswith("{")))
    assert (summary["world_size"], summary["iteration"]) == (ranks, 2)
    final = ckpt.load(tmp_path / "nccl" / "checkpoints" / "final.pt")
    assert (final["world_size"], final["env_steps"], final["config"]["device"]) == (ranks, ranks * 64 * 8 * 2, "cuda:0")


def legged_rollout(device: str, steps: int = 50, **cfg) -> torch.Tensor:
    """1 s of robot 0 trotting into the box and robot 1 walking a random command sequence, legged robots."""
    pytest.importorskip("mujoco_warp")
    env = TransportEnv(EnvConfig(num_envs=4, device=device, robot="legged", scenario="one_goal", episode_length_s=10.0, **cfg))
    env.reset_to(torch.zeros(4, 3, device=device), torch.tensor([[[-0.62, 0.0, 0.0], [-3.0, 3.0, 0.0]]], device=device).expand(4, 2, 3),
                 torch.tensor([[[5.0, 5.0]]], device=device).expand(4, 1, 2))
    gen = torch.Generator().manual_seed(0)
    commands = torch.rand(steps, 4, 2, 3, generator=gen) * torch.tensor([0.4, 0.2, 0.4]) + torch.tensor([0.1, -0.1, -0.2])
    commands[:, :, 0] = torch.tensor([0.3, 0.0, 0.0])
    return _poses(env, commands, device)


@cuda
def test_legged_graph_captured_step_equals_uncaptured_step():
    """Issue 20: the legged step (MuJoCo Warp, trot controller inside) captured in one CUDA graph."""
    captured, diff, spread = _capture_gap(legged_rollout)
    assert captured[-1, :, 0].min() > 0.03  # the box was pushed (about 5 cm in this first second)
    assert diff <= max(10 * spread, 1e-4), f"captured vs uncaptured {diff:.2e}, uncaptured run-to-run {spread:.2e}"


@cuda
def test_legged_cuda_mujoco_warp_follows_the_cpu_mujoco_c_trajectory():
    """The same second on MuJoCo's C library (CPU, tiled worlds) and on MuJoCo Warp (CUDA, one world
    each): two implementations of one model, so agreement to centimetres, not bits."""
    cpu = legged_rollout("cpu")
    gpu = legged_rollout("cuda:0", cuda_graph=False)
    err = (cpu - gpu).abs().amax(dim=(1, 2))
    assert err.max() < 0.05, f"max |cpu - gpu| per step: {err.tolist()}"


@pytest.fixture(scope="module")
def tiny_locomotion_policy(tmp_path_factory):
    """A locomotion policy trained for 2 iterations on the CPU (its numbers do not matter here)."""
    pytest.importorskip("mujoco")
    from rl.locomotion import LocomotionTrainConfig, train_locomotion

    out = tmp_path_factory.mktemp("loco")
    train_locomotion(LocomotionTrainConfig(num_envs=4, total_steps=64, steps_per_env=8, mini_batches=2, epochs=1,
                                           hidden_dims="64,32", out=str(out), progress=False))
    return str(out / "policy.npz")


@cuda
def test_learned_locomotion_policy_runs_inside_the_captured_legged_step(tiny_locomotion_policy):
    """Issue 20: the policy's MLP and joint PD run batched inside the environment step's CUDA graph."""
    def rollout(device, **cfg):
        return legged_rollout(device, steps=25, locomotion=tiny_locomotion_policy, **cfg)

    captured, diff, spread = _capture_gap(rollout)
    assert torch.isfinite(captured).all()
    assert diff <= max(10 * spread, 1e-4), f"captured vs uncaptured {diff:.2e}, uncaptured run-to-run {spread:.2e}"


@cuda
def test_locomotion_task_on_cuda_follows_the_cpu_task():
    """The training task (physics.locomotion) on MuJoCo Warp (CUDA) and MuJoCo C (CPU): same seeded
    reset and actions, observations within centimetres-scale tolerance after 0.5 s."""
    pytest.importorskip("mujoco_warp")
    from physics.locomotion import LocomotionTask, LocomotionTaskConfig

    kw = dict(num_envs=4, seed=2, push_speed=0.0, reset_speed=0.0, reset_joint_scale=(1.0, 1.0))
    cpu, gpu = LocomotionTask(LocomotionTaskConfig(**kw)), LocomotionTask(LocomotionTaskConfig(device="cuda:0", **kw))
    oc, og = cpu.reset(), gpu.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(25):
        a = 0.3 * torch.randn(4, 12, generator=gen)
        oc, *_ = cpu.step(a)
        og, *_ = gpu.step(a.to("cuda:0"))
    assert (oc - og.cpu()).abs().max() < 0.1


def test_the_gpu_tests_rollouts_run_on_the_cpu():
    """The CPU halves of the comparisons above, here in every CI run: on 2026-12-22 the first two GPU
    tests failed on an H100 because their start poses had become invalid input (the footprint check
    refuses a robot 1 mm into the box), which no CPU run had shown."""
    base = pushing_rollout("cpu")
    assert torch.isfinite(base).all() and base[-1, :, 0].min() > 0.3  # the box was pushed
    pytest.importorskip("mujoco")
    legged = legged_rollout("cpu")
    assert torch.isfinite(legged).all() and legged[-1, :, 0].min() > 0.03
