"""CPU/GPU agreement and CUDA-graph equivalence (run on a GPU host; skipped without CUDA).

Both use Warp's run-to-run deterministic mode: without it the GPU's atomic contact-force sums
change order between runs, and the comparison would measure that noise instead."""

import pytest
import torch

from physics import EnvConfig, TransportEnv

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


def pushing_rollout(device: str, steps: int = 50, **cfg) -> torch.Tensor:
    """1 s of two robots pushing the box from fixed poses with a fixed command sequence."""
    env = TransportEnv(EnvConfig(num_envs=4, device=device, scenario="one_goal", episode_length_s=10.0, deterministic=True, **cfg))
    obj = torch.tensor([[0.0, 0.0, 0.0]]).expand(4, 3)
    robots = torch.tensor([[[-0.6, 0.15, 0.0], [-0.6, -0.2, 0.1]]]).expand(4, 2, 3)
    goals = torch.tensor([[[3.0, 0.0]]]).expand(4, 1, 2)
    env.reset_to(obj.to(device), robots.to(device), goals.to(device))
    gen = torch.Generator().manual_seed(0)
    commands = torch.rand(steps, 4, 2, 3, generator=gen) * torch.tensor([0.8, 0.2, 0.3]) + torch.tensor([0.2, -0.1, -0.15])
    poses = []
    for k in range(steps):
        env.step(commands[k].to(device))
        poses.append(torch.cat([env.object_pose, env.robot_pose.reshape(4, 6)], -1).cpu())
    return torch.stack(poses)


def test_cpu_and_gpu_give_the_same_trajectory():
    cpu = pushing_rollout("cpu")
    gpu = pushing_rollout("cuda:0")
    assert cpu[-1, :, 0].min() > 0.3  # the box was pushed
    assert torch.allclose(cpu, gpu, atol=5e-3), (cpu - gpu).abs().max()


def test_graph_captured_step_equals_uncaptured_step():
    captured = pushing_rollout("cuda:0", cuda_graph=True)
    plain = pushing_rollout("cuda:0", cuda_graph=False)
    assert torch.allclose(captured, plain, atol=1e-5), (captured - plain).abs().max()
