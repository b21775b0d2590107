#!/usr/bin/env bash
# driver for the 2026-12-25 (eleventh session) GPU batch (issue 21): CoLF on legs with the follower's leader-prediction
# loss fitted to the leader's executed action. In the batch before (../legged_train_gpu_2026-12-25b_h200_std) the
# leaders' mean actions lay past the action clip (1) in 63-84 % of the steps and L_CE fitted the sampled, unclipped
# action, so the follower's prediction head explained only 0.1-0.3 of what its leader executed (R^2) where a fresh
# network on the same observations reaches 0.36-0.52. This batch continues that batch's three lambda 0.03 picks
# (std seed 0 iteration 350, seed 1 iteration 300, seed 2 iteration 400 = the shipped colf_legged) twice: arm "clip"
# with --ce-target clipped (L_CE against the leader's action clipped to the bound, as executed), arm "samp" the same
# with the default sampled target (the control: the same starts, budget and seeds; only the target differs). Both keep
# the checkpoints' exploration std, no entropy bonus, lambda 0.03, 4,096 environments x 24 steps, fixed lr 3e-4.
# Every 50th checkpoint on the host's CPU on the selection set (seed 200, 50 trials) while they train; the picks'
# report sets (seeds 100-102, 100 trials) are scored on the CPU afterwards, from the packed checkpoints. Run from /tmp/repo.
set -uo pipefail
R=/tmp/colf-gpu/r; mkdir -p $R /tmp/colf-gpu/runs /tmp/colf-gpu/pack
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "$1 at $(( $(date +%s) - t0 )) s ($(date -u +%H:%M:%S) UTC)" | tee -a $R/log.txt; }
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > $R/gpu.txt
lscpu | grep -E "Model name|^CPU\(s\)" >> $R/gpu.txt
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" >> $R/gpu.txt 2>&1
(nvidia-smi --query-gpu=timestamp,utilization.gpu,memory.used --format=csv -l 30 > $R/smi.csv 2>&1 &)
stamp start
WALL=${WALL:-930}; N=${N:-4096}
P=docs/results/legged_train_gpu_2026-12-25b_h200_std/picked
F="--robot legged --scenario train --contact free --num-envs $N --num-steps-per-env 24 --schedule fixed --learning-rate 3e-4 --entropy-coef 0 --save-interval 50 --log-interval 10 --torch-threads 1 --total-steps 400000000 --no-progress --device cuda:0"
for job in "clip 0 $P/colf_std_seed0_model_000350.pt" "clip 1 $P/colf_std_seed1_model_000300.pt" "clip 2 colf_legged" \
           "samp 0 $P/colf_std_seed0_model_000350.pt" "samp 1 $P/colf_std_seed1_model_000300.pt" "samp 2 colf_legged"; do
  set -- $job; arm=$1; s=$2; init=$3; name=colf_${arm}_seed$s
  target=sampled; [ $arm = clip ] && target=clipped
  ( timeout $((WALL + 480)) python3 -m colf_mb train --method colf --seed $s --init-from $init --ce-target $target $F --max-wall-s $WALL --out /tmp/colf-gpu/runs --run-name $name > $R/train_$name.log 2>&1; echo "train $name rc=$?" >> $R/log.txt; stamp "train $name" ) &
done
sleep 60
OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python3 -m studies.select_checkpoints /tmp/colf-gpu/runs --every 50 --trials 50 --seed 200 --workers ${WORKERS:-9} --watch --idle-s 900 --top 1 --out $R/selection > $R/selection.txt 2>&1 &
wait
stamp "trained and selected"
# pack: per run the every-50th checkpoints from iteration 100 and final.pt, weights only (8 files of 16 MiB come back a call)
python3 - <<'PY'
import tarfile, tempfile
from pathlib import Path
from studies.pack_runs import weights_only
for run in sorted(Path("/tmp/colf-gpu/runs").iterdir()):
    cks = [p for p in sorted((run / "checkpoints").glob("model_*.pt")) if int(p.stem.split("_")[1]) >= 100]
    cks.append(run / "checkpoints" / "final.pt")
    with tempfile.TemporaryDirectory() as tmp, tarfile.open(f"/tmp/colf-gpu/pack/{run.name}.tar", "w") as tar:
        for p in cks:
            if p.exists():
                weights_only(p, Path(tmp) / p.name)
                tar.add(Path(tmp) / p.name, arcname=f"{run.name}/{p.name}")
PY
cd /tmp/colf-gpu && tar -czf pack/logs.tgz r runs/*/config.json runs/*/scalars.jsonl
stamp packed
