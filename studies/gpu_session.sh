#!/usr/bin/env bash
# One GPU session in three commands, each under the device's 10-minute limit (the wheel parts must
# already be in /tmp/gpu-parts, see ../shared/gpu/README.md; .gpu3 and the tracked tree together now
# pass the device's 64 MiB carry limit, so move .gpu3's newton, pyglet and gym wheels into .gpu4/,
# which git ignores, and send it in a fourth command before install.sh). Results are kept in /tmp/colf-gpu on
# the host (the output folder is emptied between commands) and each phase copies its own archive
# into OUT:
#   bash studies/gpu_session.sh env   "$OUT"  # install, GPU tests, environment scaling sweep
#   bash studies/gpu_session.sh bench "$OUT"  # training, perception and gradient throughput
#   bash studies/gpu_session.sh train "$OUT"  # SEEDS x 5 methods side by side (studies/gpu_train.sh)
#   bash studies/gpu_session.sh paper "$OUT"  # the paper study's perception-based execution of the runs
#                                             # carried in runs/paper (this session's runs fill gaps only)
#   bash studies/gpu_session.sh profile "$OUT" # kernel profiles (Warp and CUPTI), full/bare step and VMAS at
#                                             # PROFILE_SIZES, training throughput in float32 and bfloat16
#   bash studies/gpu_session.sh studies "$OUT" # full misalignment and real_scenarios (perception) runs
#   bash studies/gpu_session.sh perf "$OUT"    # GPU tests, kernel profile at two contact capacities, REPEATS
#                                             # sweeps of the full step beside VMAS, the bare step
#                                             # (CAP_COMPARE=0 skips the 30-per-world capacity)
#   bash studies/gpu_session.sh train-start "$OUT" # studies/gpu_train.sh in its own process session, so that
#                                             # training longer than one command outlives it; waits WAIT_S
#   bash studies/gpu_session.sh train-wait "$OUT"  # waits up to WAIT_S more, then returns the packed runs
# Phases that find the wheels not yet installed install them first.
set -uo pipefail
phase=${1:?phase: env, check, bench, train, train-start, train-wait, paper, profile, perf or studies}
out=${2:?output folder}
keep=/tmp/colf-gpu/${phase%-*}  # train-start and train-wait share train's folder
mkdir -p "$out" "$keep"
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "[$phase] $1 at $(( $(date +%s) - t0 )) s"; }
if ! python3 -c "import warp, newton" 2>/dev/null; then
  bash /tmp/gpu-parts/install.sh > "$keep/install.txt" 2>&1 || { tail -5 "$keep/install.txt"; exit 1; }
  [ -f .gpucache/warp_cache.tgz ] && mkdir -p /root/.cache && tar xzf .gpucache/warp_cache.tgz -C /root/.cache
fi
case $phase in
env|check)
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$keep/gpu.txt"
  python3 -c "import torch, warp, newton; print('torch', torch.__version__, 'warp', warp.__version__, 'newton', newton.__version__)" 2>&1 | tail -1 | tee -a "$keep/gpu.txt"
  timeout 480 python3 -m pytest -q -p no:cacheprovider -rA tests/test_gpu.py > "$keep/gpu_tests.txt" 2>&1
  grep -E "PASSED|FAILED|passed|failed|^E  " "$keep/gpu_tests.txt" | tail -12
  stamp "tests done"
  mkdir -p /tmp/colf-gpu/env && cp "$keep/gpu_tests.txt" /tmp/colf-gpu/env/ 2>/dev/null
  if [ "$phase" = check ]; then
    for n in 4 256; do
      timeout 90 python3 -m colf_mb bench diff --device cuda:0 --num-envs $n --steps 50 --json > "$keep/diff_$n.json" 2> "$keep/diff_$n.err" \
        && cat "$keep/diff_$n.json" || tail -3 "$keep/diff_$n.err"
    done
    stamp "diff bench done"
  else
  SIZES=${SIZES:-256,1024,4096,16384,65536} STEPS=${STEPS:-200} timeout 330 bash studies/gpu_env_scaling.sh "$keep/scaling" 2>&1 | tail -8
  stamp "scaling done"
  fi
  ;;
bench)
  timeout 300 python3 -m colf_mb bench train --method colf --num-envs ${TRAIN_SIZES:-1024,4096,16384,65536} --iterations 10 --device cuda:0 \
    --json --plot "$keep/train_scaling_gpu.png" > "$keep/train_gpu.json" 2> "$keep/train.err" && cat "$keep/train_gpu.json" || tail -3 "$keep/train.err"
  stamp "train bench done"
  for n in 16 128; do
    timeout 120 python3 -m colf_mb bench perception --device cuda:0 --num-envs $n --steps 100 --json > "$keep/perception_$n.json" 2> "$keep/perception_$n.err" \
      && cat "$keep/perception_$n.json" || tail -3 "$keep/perception_$n.err"
  done
  stamp "perception bench done"
  for n in 4 256; do
    timeout 90 python3 -m colf_mb bench diff --device cuda:0 --num-envs $n --steps 50 --json > "$keep/diff_$n.json" 2> "$keep/diff_$n.err" \
      && cat "$keep/diff_$n.json" || tail -3 "$keep/diff_$n.err"
  done
  stamp "diff bench done"
  ;;
train|train-start)
  flags=""
  grep -q "test_graph_captured_step_equals_uncaptured_step PASSED" /tmp/colf-gpu/env/gpu_tests.txt 2>/dev/null || flags="--no-cuda-graph"
  echo "train flags: ${flags:-none}"
  ;;&
train-start)
  rm -f "$keep/done"
  (TRAIN_FLAGS="$flags" SEEDS=${SEEDS:-"0 1 2"} TOTAL_STEPS=${TOTAL_STEPS:-4000000000} WALL=${WALL:-600} TRIALS=${TRIALS:-0} \
    setsid bash -c "bash studies/gpu_train.sh $keep > $keep/driver.log 2>&1; echo \$? > $keep/done" < /dev/null > /dev/null 2>&1 &)
  ;;&
train-start|train-wait)
  until [ -f "$keep/done" ] || [ $(( $(date +%s) - t0 )) -ge ${WAIT_S:-560} ]; do sleep 20; done
  for log in "$keep"/runs/*.log; do echo "$(basename "$log"): $(tail -n 1 "$log" | cut -c1-160)"; done
  if [ -f "$keep/done" ]; then
    echo "training and packing finished, status $(cat "$keep/done")"; tail -12 "$keep/driver.log"
    cp "$keep"/trained_*.tgz "$keep"/eval.json "$out"/ 2>/dev/null
  else
    stamp "still training"
  fi
  ;;
train)
  TRAIN_FLAGS="$flags" SEEDS=${SEEDS:-"1 2"} TOTAL_STEPS=${TOTAL_STEPS:-23592960} WALL=${WALL:-400} TRIALS=${TRIALS:-100} \
    timeout 560 bash studies/gpu_train.sh "$keep" 2>&1 | tail -14
  stamp "train done"
  cp "$keep"/trained_*.tgz "$keep"/eval.json "$out"/ 2>/dev/null
  tail -n 2 "$keep"/runs/*.log | cut -c1-300 > "$keep/train_logs.txt"
  ;;
paper)
  runs=/tmp/colf-gpu/paper_runs
  mkdir -p $runs && cp -r runs/paper/* $runs/ 2>/dev/null
  # runs trained in this session fill in only what the carried runs/paper lacks: one table, one budget
  for r in /tmp/colf-gpu/train/runs/*_seed*; do [ -d "$r/checkpoints" ] && [ ! -e "$runs/$(basename "$r")" ] && ln -sfn "$r" "$runs/$(basename "$r")"; done
  ls $runs
  timeout 580 python3 -m colf_mb study paper --execution "${EXECUTION:-perception}" --device cuda:0 --runs $runs --out "$keep" 2>&1 | tail -5
  stamp "paper study done"
  ;;
profile)
  nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$keep/gpu.txt"
  for n in ${PROFILE_SIZES:-16384 65536}; do
    timeout 150 python3 -m colf_mb bench env --device cuda:0 --num-envs $n --steps 50 --profile --json > "$keep/profile_$n.json" 2> "$keep/profile_$n.err" \
      || tail -3 "$keep/profile_$n.err"
    cp "$keep/profile_$n.json" "$out/" 2>/dev/null
    stamp "profile $n done"
  done
  sizes=$(echo ${PROFILE_SIZES:-16384 65536} | tr ' ' ,)
  timeout 120 python3 -m colf_mb bench env --device cuda:0 --num-envs $sizes --steps 200 --peer vmas --json > "$keep/env_full.json" 2> "$keep/env_full.err" || tail -3 "$keep/env_full.err"
  timeout 90 python3 -m colf_mb bench env --device cuda:0 --num-envs $sizes --steps 200 --bare --json > "$keep/env_bare.json" 2> "$keep/env_bare.err" || tail -3 "$keep/env_bare.err"
  cp "$keep"/env_*.json "$out/" 2>/dev/null
  stamp "env bench done"
  for precision in float32 bfloat16; do
    timeout 150 python3 -m colf_mb bench train --method colf --num-envs ${TRAIN_SIZES:-4096,16384} --iterations 10 --device cuda:0 \
      --update-precision $precision --json > "$keep/train_$precision.json" 2> "$keep/train_$precision.err" || tail -3 "$keep/train_$precision.err"
    cp "$keep/train_$precision.json" "$out/" 2>/dev/null
    stamp "train bench $precision done"
  done
  ;;
perf)
  # GPU tests, the kernel profile, REPEATS sweeps of the full step with VMAS beside it, the bare step,
  # then the same at Newton's own contact-buffer estimate (30 per world) for comparison; most
  # important first, each result copied to OUT as it is written
  nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$keep/gpu.txt"
  timeout 480 python3 -m pytest -q -p no:cacheprovider -rA tests/test_gpu.py > "$keep/gpu_tests.txt" 2>&1
  grep -E "PASSED|FAILED|passed|failed|^E  " "$keep/gpu_tests.txt" | tail -8
  mkdir -p /tmp/colf-gpu/env && cp "$keep/gpu_tests.txt" "$out/" && cp "$keep/gpu_tests.txt" /tmp/colf-gpu/env/
  stamp "tests done"
  sizes=${PERF_SIZES:-16384,65536}
  profile() {  # $1: contacts per world (0: automatic)
    timeout 120 python3 -m colf_mb bench env --device cuda:0 --num-envs 65536 --steps 50 --profile --contacts-per-world $1 --json \
      > "$keep/profile_65536_cap$1.json" 2> "$keep/profile_cap$1.err" || tail -3 "$keep/profile_cap$1.err"
    cp "$keep/profile_65536_cap$1.json" "$out/" 2>/dev/null
    stamp "profile, contacts per world $1, done"
  }
  sweep() {  # $1: output name, then bench env flags
    name=$1; shift
    timeout 120 python3 -m colf_mb bench env --device cuda:0 --num-envs $sizes --steps 200 --json "$@" > "$keep/$name.json" 2> "$keep/$name.err" || tail -3 "$keep/$name.err"
    cp "$keep/$name.json" "$out/" 2>/dev/null
    stamp "$name done"
  }
  profile 0
  sweep env_full_1 --peer vmas
  sweep env_bare --bare
  for r in $(seq 2 ${REPEATS:-3}); do sweep env_full_$r --peer vmas; done
  if [ "${CAP_COMPARE:-1}" = 1 ]; then
    profile 30
    sweep env_full_cap30 --contacts-per-world 30
  fi
  ;;
studies)
  for study in ${STUDIES:-misalignment real_scenarios}; do
    timeout ${STUDY_LIMIT_S:-280} python3 -m colf_mb study $study --device cuda:0 --out "$out/studies" > "$keep/$study.txt" 2>&1
    tail -3 "$keep/$study.txt"
    stamp "$study done"
  done
  ;;
*) echo "unknown phase $phase; valid: env, check, bench, train, train-start, train-wait, paper, profile, perf, studies"; exit 2 ;;
esac
(cd /tmp/colf-gpu && tar czf "$out/${phase%-*}.tgz" --exclude='*.tgz' --exclude='checkpoints' --exclude='events.*' "${phase%-*}")
ls -la "$out"
