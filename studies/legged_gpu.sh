#!/usr/bin/env bash
# GPU session for the legged robot model (EnvConfig(robot="legged"): SolverMuJoCo on MuJoCo Warp).
# Not run yet: prepared on the 2-core CPU on 2026-12-17. Run from the repository root on one GPU:
#   bash studies/legged_gpu.sh [OUT_DIR]
# Writes JSON/log files into OUT_DIR (default docs/results/legged_gpu_$(date +%F)).
set -euo pipefail
OUT=${1:-docs/results/legged_gpu_$(date +%F)}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv > "$OUT/gpu.csv" || true
python3 -c "import mujoco, mujoco_warp, newton, warp; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__)" | tee "$OUT/versions.txt"

# 1. legged tests on the GPU device (the CPU tests run in CI; this checks the MuJoCo Warp path builds and steps)
python3 - <<'PY' 2>&1 | tee "$OUT/legged_cuda_smoke.log"
import torch
from physics import EnvConfig, TransportEnv
for graph in (False, True):
    env = TransportEnv(EnvConfig(num_envs=64, device="cuda:0", robot="legged", cuda_graph=graph, episode_length_s=100.0))
    env.reset()
    a = torch.zeros(64, 2, 3, device="cuda:0"); a[:, :, 0] = 0.5
    for _ in range(100):
        obs, r, te, tr, info = env.step(a)
    print("cuda_graph", graph, "terminated", int(te.sum()), "mean tilt", float(env.robot_tilt.mean()),
          "mean speed", float(env.robot_velocity[..., :2].norm(dim=-1).mean()))
PY

# 2. captured step equals the uncaptured one (same seed, same actions)
python3 - <<'PY' 2>&1 | tee "$OUT/legged_graph_equal.log"
import torch
from physics import EnvConfig, TransportEnv
outs = []
for graph in (False, True):
    env = TransportEnv(EnvConfig(num_envs=16, device="cuda:0", robot="legged", cuda_graph=graph, seed=3))
    env.reset()
    g = torch.Generator(device="cuda:0").manual_seed(0)
    for _ in range(50):
        env.step(torch.rand(16, 2, 3, generator=g, device="cuda:0") * 2 - 1)
    outs.append(env.body_q.clone())
print("max |body_q graph - eager|", float((outs[0] - outs[1]).abs().max()))
PY

# 3. throughput beside base in the same run
colf-mb bench env --device cuda:0 --robot legged,base --num-envs 1024,4096,16384 --steps 200 --json > "$OUT/bench_env_gpu.json"
colf-mb bench env --device cuda:0 --robot legged,base --num-envs 1024,4096,16384 --steps 200 | tee "$OUT/bench_env_gpu.txt"
