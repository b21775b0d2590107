#!/usr/bin/env bash
# Data-parallel training throughput (issue 22): CoLF at NUM_ENVS environments per GPU under torchrun
# on 1, 2, 4 and 8 GPUs of this host (GPUS), ITERATIONS iterations each; then one JSON line per GPU
# count: mean env-steps/s (all ranks' env-steps on rank 0's clock) after the first WARMUP iterations,
# and the speed-up over one GPU. DEVICE=cpu runs the same with CPU ranks (gloo). Needs a host with
# max(GPUS) GPUs; run it after installing the wheels:
#   PYTHONPATH=/tmp/site:$PWD bash studies/gpu_dist_scaling.sh OUT_DIR
set -euo pipefail
out=${1:-results/gpu_dist_scaling}
envs=${NUM_ENVS:-16384}
iterations=${ITERATIONS:-30}
warmup=${WARMUP:-5}
mkdir -p "$out"
for n in ${GPUS:-1 2 4 8}; do
  torchrun --standalone --nproc_per_node="$n" -m colf_mb train --distributed --device "${DEVICE:-cuda}" --method colf \
    --num-envs "$envs" --total-steps $((n * envs * 24 * iterations)) --out "$out" --run-name "colf_gpus$n" \
    --overwrite --no-progress --save-interval 1000 ${TRAIN_FLAGS:-} > "$out/colf_gpus$n.log" 2>&1
done
python3 - "$out" "$envs" "$warmup" ${GPUS:-1 2 4 8} <<'EOF'
import json, sys
out, envs, warmup, counts = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), [int(n) for n in sys.argv[4:]]
rates = {}
for n in counts:
    rows = [json.loads(line) for line in open(f"{out}/colf_gpus{n}/scalars.jsonl")][warmup:]
    rates[n] = sum(r["perf/steps_per_s"] for r in rows) / len(rows)
for n in counts:
    print(json.dumps({"gpus": n, "num_envs_per_gpu": envs, "steps_per_s": round(rates[n]),
                      "speedup_over_1": round(rates[n] / rates[1], 3) if 1 in rates else None}))
EOF
