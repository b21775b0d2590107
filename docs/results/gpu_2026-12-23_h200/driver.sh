#!/usr/bin/env bash
# driver for the 2026-12-23 H100 batch (issue 20 speed): run from /tmp/repo
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
stamp start
B() { tag=$1; shift; timeout 200 python3 -m colf_mb bench env --device cuda:0 --steps 200 --json "$@" > $R/$tag.json 2> $R/$tag.err; echo "$tag rc=$?" >> $R/log.txt; stamp "$tag"; }
timeout 400 python3 -m colf_mb bench env --device cuda:0 --robot legged --num-envs 64 --steps 5 --json > $R/warmup.json 2> $R/warmup.err; stamp warmup
timeout 200 python3 -m colf_mb bench env --device cuda:0 --robot legged --num-envs 64 --steps 5 --mujoco-integrator euler --json > $R/warmup_euler.json 2> $R/warmup_euler.err; stamp warmup_euler
B a1_implicitfast_16384 --robot legged --num-envs 16384
B b1_euler_16384 --robot legged --num-envs 16384 --mujoco-integrator euler
B a2_implicitfast_16384 --robot legged --num-envs 16384
B b2_euler_16384 --robot legged --num-envs 16384 --mujoco-integrator euler
B t_euler_sizes --robot legged,base --num-envs 1024,4096,16384 --mujoco-integrator euler
B a3_implicitfast_16384 --robot legged --num-envs 16384
B b3_euler_16384 --robot legged --num-envs 16384 --mujoco-integrator euler
B l_learned_euler_16384 --robot legged --num-envs 16384 --mujoco-integrator euler --locomotion learned
B t_implicitfast_sizes --robot legged,base --num-envs 1024,4096,16384
timeout 240 python3 -m pytest -v --tb=short -p no:cacheprovider -rA tests/test_gpu.py -k "legged or locomotion" > $R/gpu_tests_legged.txt 2>&1; stamp gputests
rm -rf /tmp/old && cp -r /tmp/repo /tmp/old && cp /tmp/gpuold/physics/*.py /tmp/old/physics/ && (cd /tmp/old && PYTHONPATH=/tmp/site:/tmp/old timeout 200 python3 -m colf_mb bench env --device cuda:0 --steps 200 --json --robot legged --num-envs 16384 > $R/o_old_38ce660_16384.json 2> $R/o_old.err); stamp old
timeout 150 python3 -m colf_mb bench env --device cuda:0 --robot legged --num-envs 16384 --steps 20 --mujoco-integrator euler --profile > $R/profile_euler.txt 2>&1; stamp profile
du -sh ~/.cache/warp > $R/warpcache_size.txt 2>&1
stamp done
