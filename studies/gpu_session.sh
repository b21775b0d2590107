#!/usr/bin/env bash
# One GPU session in one command (after the wheel parts are in /tmp/gpu-parts, see
# ../shared/gpu/README.md): install, restore a Warp kernel cache if carried in .gpucache/, run the
# GPU tests, time the environment, then train all methods and seeds (studies/gpu_train.sh).
set -uo pipefail
out=${1:?output folder}
mkdir -p "$out"
bash /tmp/gpu-parts/install.sh > /dev/null 2>&1 || { echo "wheel install failed"; exit 1; }
[ -f .gpucache/warp_cache.tgz ] && mkdir -p /root/.cache && tar xzf .gpucache/warp_cache.tgz -C /root/.cache
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
python3 -m pytest -q -p no:cacheprovider tests/test_gpu.py 2>&1 | tail -6 | tee "$out/gpu_tests.txt"
graph_flag=""
grep -q "2 passed" "$out/gpu_tests.txt" || graph_flag="--no-cuda-graph"
echo "tests done at $(( $(date +%s) - t0 )) s; train flags: ${graph_flag:-none}"
python3 -m colf_mb bench env --device cuda:0 --num-envs "${SIZES:-4096,16384,65536}" --steps 200 --peer vmas --json > "$out/env_gpu.json" 2> "$out/bench_err.txt" || tail -5 "$out/bench_err.txt"
python3 -m colf_mb bench env --device cuda:0 --num-envs "${SIZES:-4096,16384,65536}" --steps 200 --bare --json > "$out/env_gpu_bare.json" 2>> "$out/bench_err.txt" || tail -5 "$out/bench_err.txt"
python3 - "$out" <<'PY'
import json, sys
for name in ("env_gpu", "env_gpu_bare"):
    try:
        rows = json.load(open(f"{sys.argv[1]}/{name}.json"))
    except Exception as err:
        print(name, "missing", err); continue
    for r in rows:
        print(name, r["num_envs"], f"{r['env_steps_per_s']:,.0f}", f"vmas {r.get('vmas_env_steps_per_s', 0):,.0f}", "graph" if r["cuda_graph"] else "no graph")
PY
echo "bench done at $(( $(date +%s) - t0 )) s"
TRAIN_FLAGS="$graph_flag" bash studies/gpu_train.sh "$out" 2>&1 | tail -20
echo "train done at $(( $(date +%s) - t0 )) s"
tail -2 "$out"/runs/*_seed0.log
# what comes back is limited to 8 files: the evaluation, one archive per method, and the logs
(cd "$out" && tar czf logs.tgz runs/*.log *.txt env_gpu*.json 2>/dev/null; rm -rf runs ./*.txt env_gpu*.json)
ls -la "$out"
