#!/usr/bin/env bash
# Trains every method and seed in parallel on one GPU for TOTAL_STEPS env-steps each (stopping early at
# WALL seconds; the step count reached is in each checkpoint and in eval.json), then evaluates
# each final checkpoint with ground-truth positions and packs weights-only checkpoints and learning
# curves into OUT/trained.tgz. Run on the GPU host after installing the wheels:
#   PYTHONPATH=/tmp/site:$PWD TOTAL_STEPS=23592960 WALL=480 bash studies/gpu_train.sh OUT_DIR
# On the legged robots (issue 21): TRAIN_FLAGS="--robot legged"; INIT_FROM=shipped fine-tunes each method
# from its shipped base checkpoint (--init-from METHOD) instead of training from scratch.
set -euo pipefail
out=${1:-results/gpu_train}
wall=${WALL:-480}
envs=${NUM_ENVS:-4096}
seeds=${SEEDS:-"0 1 2"}
methods=${METHODS:-"mappo mappo_aac colf_no_aac colf_no_ce colf"}
mkdir -p "$out/runs"
for m in $methods; do
  for s in $seeds; do
    python3 -m colf_mb train --method "$m" --seed "$s" --device "${DEVICE:-cuda:0}" --num-envs "$envs" \
      --total-steps "${TOTAL_STEPS:-4000000000}" --max-wall-s "$wall" --out "$out/runs" --run-name "${m}_seed${s}" \
      --no-progress --torch-threads 1 --log-interval 5 ${INIT_FROM:+--init-from "$m"} ${TRAIN_FLAGS:-} > "$out/runs/${m}_seed${s}.log" 2>&1 &
  done
done
wait
python3 studies/pack_runs.py "$out/runs" --device "${DEVICE:-cuda:0}" --trials "${TRIALS:-100}" --out "$out"
