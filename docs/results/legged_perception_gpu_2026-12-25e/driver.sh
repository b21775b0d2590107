#!/usr/bin/env bash
# driver for the 2026-12-25 (thirteenth session) GPU batch (issue 21, second target): the legged policies under
# perception with --object-touch (while a robot touches the box, its box estimate is put at the contact distance on
# its bearing: at contact the camera no longer sees the box's near face). The same cells, trial seeds (0-2), trial
# count (100) and device kind as ../legged_perception_gpu_2026-12-25d/, which ran the camera alone (the paper's rule),
# so the two batches compare start for start. Evaluation only; first largest_check.py (the GPU path of
# --localize-component largest against scipy). Cells in jobs.txt, run by studies/gpu_eval_pool.sh. Run from
# the repository root on the device (/tmp/repo) after the wheels are installed into /tmp/site.
set -uo pipefail
mkdir -p /tmp/colf-gpu/r
PYTHONPATH=/tmp/site:$PWD python3 docs/results/legged_perception_gpu_2026-12-25e/largest_check.py > /tmp/colf-gpu/r/largest_check.json 2>&1
WORKERS=${WORKERS:-6} bash studies/gpu_eval_pool.sh docs/results/legged_perception_gpu_2026-12-25e/jobs.txt
