#!/usr/bin/env bash
# driver for the 2026-12-23 evening GPU batch (issue 20: legged GPU tests; issue 21: CoLF / MAPPO (AAC) fine-tunes on legs
# with many small updates, every 50th checkpoint evaluated on the host's CPU as it appears). Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R/evals
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
git log -1 --format=%H > $R/tree.txt 2>/dev/null || true
stamp start
# issue 20: the four legged GPU tests on this tree (they compile MuJoCo Warp's kernels first)
( timeout 560 python3 -m pytest -v --tb=short -p no:cacheprovider -rA tests/test_gpu.py -k "legged or locomotion" > $R/gpu_tests_legged.txt 2>&1; echo "gputests rc=$?" >> $R/log.txt; stamp gputests ) &
# issue 21: fine-tunes from the shipped base checkpoints, 256 envs x 24 steps (6,144 samples an iteration, as the CPU recipe's 64 x 96), fixed lr 1e-4
WALL=${WALL:-840}
F="--robot legged --scenario train --contact free --num-envs 256 --num-steps-per-env 24 --schedule fixed --learning-rate 1e-4 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for job in "colf 0" "colf 1" "colf 2" "mappo_aac 0"; do
  set -- $job
  ( timeout $((WALL + 420)) python3 -m colf_mb train --method $1 --seed $2 --init-from $1 $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name ${1}_seed$2 > $R/train_${1}_seed$2.log 2>&1; echo "train $1 $2 rc=$?" >> $R/log.txt; stamp "train $1 $2" ) &
done
# the host's CPU evaluates (MuJoCo's C library): first the shipped colf_legged on the selection trial set (warms Warp's CPU cache)
OMP_NUM_THREADS=1 timeout 600 python3 -m colf_mb eval --checkpoint colf_legged --robot legged --scenario one_goal --contact free --trials 50 --seed 200 --json --device cpu > $R/evals/shipped_colf_legged_s200.json 2> $R/evals/shipped.err
stamp "cpu warm-up eval"
python3 - <<'PY' &
import subprocess, time, pathlib, os
runs = pathlib.Path("/tmp/colf-gpu/runs"); out = pathlib.Path("/tmp/colf-gpu/r/evals"); log = pathlib.Path("/tmp/colf-gpu/r/log.txt")
done, running = set(), []
def trainers_alive():
    return subprocess.run(["pgrep", "-f", "colf_mb train"], capture_output=True).returncode == 0
while True:
    alive = trainers_alive()
    for p in sorted(runs.glob("*/checkpoints/model_*.pt"), key=lambda p: p.stat().st_mtime):
        it = int(p.stem.split("_")[1]); run = p.parent.parent.name
        if it % 50 or (run, it) in done: continue
        if time.time() - p.stat().st_mtime < 3: continue
        if len([r for r in running if r.poll() is None]) >= 8: break
        done.add((run, it))
        dest = out / f"{run}_{it:05d}_s200.json"
        running.append(subprocess.Popen(f"OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 timeout 300 python3 -m colf_mb eval --checkpoint {p} --robot legged --scenario one_goal --contact free --trials 50 --seed 200 --json --device cpu > {dest} 2> {dest}.err", shell=True))
    if not alive and all(r.poll() is not None for r in running):
        pending = [p for p in runs.glob("*/checkpoints/model_*.pt") if int(p.stem.split("_")[1]) % 50 == 0 and (p.parent.parent.name, int(p.stem.split("_")[1])) not in done]
        if not pending: break
    time.sleep(5)
with log.open("a") as f: f.write(f"watcher done, {len(done)} evaluations\n")
PY
wait
stamp "all done"
# weights-only copies of every 50th checkpoint, for the CPU here
python3 - <<'PY'
import torch, pathlib
for p in pathlib.Path("/tmp/colf-gpu/runs").glob("*/checkpoints/model_*.pt"):
    it = int(p.stem.split("_")[1])
    if it % 50: continue
    d = torch.load(p, map_location="cpu", weights_only=False)
    for k in ("optimizer", "rng"): d.pop(k, None)
    dest = pathlib.Path("/tmp/colf-gpu/w") / p.parent.parent.name; dest.mkdir(parents=True, exist_ok=True)
    torch.save(d, dest / p.name)
PY
stamp packed
