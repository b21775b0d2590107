#!/usr/bin/env bash
# GPU session for the legged robot model (EnvConfig(robot="legged"): SolverMuJoCo on MuJoCo Warp), one
# phase per device command (each under its 10-minute limit). Run from the repository root on one GPU
# after the wheel parts (.gpu1-.gpu7) are in /tmp/gpu-parts (../shared/gpu/README.md):
#   bash studies/legged_gpu.sh tests OUT   # install, tests/test_gpu.py (legged graph + CPU/GPU), legged study at 100 envs
#   bash studies/legged_gpu.sh bench OUT   # colf-mb bench env --robot legged,base at 1,024 / 4,096 / 16,384
#   bash studies/legged_gpu.sh train-legged OUT   # issue 21: METHODS x SEEDS trained on legs for WALL s (INIT_FROM=shipped: fine-tuned; SELECT_WORKERS:
#                                                 # checkpoints chosen on a selection set meanwhile, studies/select_checkpoints.py), evaluated (TRIALS,
#                                                 # 0: packed only), then study transfer (STUDY_TRIALS, 0: skipped)
#   bash studies/legged_gpu.sh locomotion OUT   # colf-mb train-locomotion on the GPU for TRAIN_S s (LOCO_ENVS robots, LOCO_ARGS: more options;
#                                               # TRAIN2_S: then a narrow-reward fine-tune), then the legged study with each;
#                                               # LOCO_STAGES="1" / "2": one stage per command (stage 2 starts from the host's stage 1),
#                                               # LOCO_STUDY: the stages to study ("": none)
# Uploads: the tracked tree is about 35 MiB and one upload carries 64 MiB in all, so the wheels (about 190 MB
# with mujoco and mujoco-warp) go in parts of at most 28 MiB, one folder per command.
# train-legged on 2026-12-22 (docs/results.md, "Policies trained on the legged robots, on a GPU"): the defaults
# (4,096 envs x 24 steps, adaptive rate) learned little in 13.6 M env-steps, and so did NUM_ENVS=1024
# TRAIN_FLAGS="--schedule fixed --learning-rate 1e-4 --num-steps-per-env 96" (CoLF 0.03 at 7.6 M, 77 iterations);
# the CPU fine-tune that reached 0.43 made about 1,600 iterations of 64 envs x 96 steps. 2026-12-23 (docs/results.md): NUM_ENVS=256
# TRAIN_FLAGS="--num-steps-per-env 24 --schedule fixed --learning-rate 1e-4 --save-interval 50" SELECT_WORKERS=8, four runs side by
# side, 1,310 iterations in 1,080 s (8,200 env-steps/s each): CoLF 0.06-0.16, MAPPO (AAC) 0.60 (SR<0.75, seed 100).
# Since 2026-12-23 night --init-from refits the observation statistics when the checkpoint was trained on base (--init-from-obs-stats
# auto; docs/results.md, "Observation statistics refit on legs"); runs before it kept base's.
# Locomotion that met issue 20's targets (9.0 min, 2026-12-22): TRAIN_S=360 TRAIN2_S=180 LOCO_ARGS="--turn-prob 0.2 --error-memory-s 1.0".
# A run that exists already continues only with --resume (colf-mb train refuses a fresh start in its folder).
# Continue a run on the same host: python3 -m colf_mb train-locomotion --resume /tmp/colf-gpu/legged/locomotion/locomotion/checkpoint.pt --time-budget-s S
# (it stays on cuda:0; copy the folder first, --resume writes into it).
# Results are also kept in /tmp/colf-gpu/legged/<phase>[_TAG] on the host (TAG: a second run of a phase, e.g. scratch).
# bench: SIZES, BENCH_ROBOTS (legged,base), BENCH_ARGS (more bench env options, e.g. --mujoco-iterations 10), OPTION_SETS (after the
# sizes: legged alone at OPTION_ENVS (16,384) once per '|'-separated set of bench env options, e.g. "--mujoco-solver cg|--mujoco-jacobian dense"),
# PROFILE_S=0 skips the kernel profile. DEVICE=cpu runs a phase on the CPU (a check of the script).
set -uo pipefail
phase=${1:?phase: tests, bench, locomotion or train-legged}
OUT=${2:?output folder}
keep=/tmp/colf-gpu/legged/$phase${TAG:+_$TAG}  # one folder per phase (and TAG): OUT gets this phase's files only
mkdir -p "$OUT" "$keep"
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
t0=$(date +%s)
stamp() { echo "[$phase] $1 at $(( $(date +%s) - t0 )) s" | tee -a "$keep/log.txt"; }
if ! python3 -c "import warp, newton, mujoco_warp" 2>/dev/null; then
  bash /tmp/gpu-parts/install.sh > "$keep/install.txt" 2>&1 || { tail -5 "$keep/install.txt"; exit 1; }
fi
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$keep/gpu.txt"
python3 -c "import mujoco, mujoco_warp, newton, warp, torch; print('mujoco', mujoco.__version__, 'newton', newton.__version__, 'warp', warp.__version__, 'torch', torch.__version__)" 2>&1 | tail -1 >> "$keep/gpu.txt"
cat "$keep/gpu.txt"
case $phase in
tests)
  # legged tests first (issue 20), each half under its own limit, one line per test as it ends (-v), so a
  # killed run still says which tests passed; failure details come at the end of each half
  timeout ${TEST_S:-240} python3 -m pytest -v --tb=short -p no:cacheprovider -rA tests/test_gpu.py -k "legged or locomotion" > "$keep/gpu_tests_legged.txt" 2>&1
  timeout ${TEST_S:-240} python3 -m pytest -v --tb=short -p no:cacheprovider -rA tests/test_gpu.py -k "not legged and not locomotion" > "$keep/gpu_tests.txt" 2>&1
  grep -hE "PASSED|FAILED|ERROR|passed|failed|^E  " "$keep/gpu_tests_legged.txt" "$keep/gpu_tests.txt" | grep -v "^PASSED\|^FAILED" | tail -24
  stamp "gpu tests done"
  timeout ${STUDY_S:-200} python3 -m colf_mb study legged --device ${DEVICE:-cuda:0} --out "$keep" > "$keep/study.txt" 2>&1; tail -3 "$keep/study.txt"
  cat "$keep/legged/tracking.md" "$keep/legged/pushing.md" 2>/dev/null
  stamp "legged study done"
  ;;
bench)
  # the first process compiles MuJoCo Warp's kernels (most of a 100 s limit on an H100, 2026-12-22): warm the cache first
  timeout ${WARM_S:-300} python3 -m colf_mb bench env --device ${DEVICE:-cuda:0} --robot legged --num-envs 64 --steps 5 --json > "$keep/bench_warmup.json" 2>&1
  stamp "bench warm-up done"
  for n in ${SIZES:-1024 4096 16384}; do
    timeout ${BENCH_S:-150} python3 -m colf_mb bench env --device ${DEVICE:-cuda:0} --robot ${BENCH_ROBOTS:-legged,base} --num-envs $n --steps ${STEPS:-200} ${BENCH_ARGS:-} --json \
      > "$keep/bench_env_$n.json" 2> "$keep/bench_env_$n.err" && cat "$keep/bench_env_$n.json" || tail -4 "$keep/bench_env_$n.err"
    stamp "bench $n done"
  done
  IFS='|' read -ra sets <<< "${OPTION_SETS:-}"
  k=0
  for opts in "${sets[@]}"; do
    k=$((k + 1))
    echo "option set $k: $opts" | tee -a "$keep/option_sets.txt"
    timeout ${BENCH_S:-150} python3 -m colf_mb bench env --device ${DEVICE:-cuda:0} --robot legged --num-envs ${OPTION_ENVS:-16384} --steps ${STEPS:-200} $opts --json \
      > "$keep/bench_options_$k.json" 2> "$keep/bench_options_$k.err" && cat "$keep/bench_options_$k.json" || tail -4 "$keep/bench_options_$k.err"
    stamp "option set $k done"
  done
  # where the legged step's time goes (each Warp kernel, MuJoCo Warp's included; uncaptured)
  [ "${PROFILE_S:-120}" -gt 0 ] && timeout ${PROFILE_S:-120} python3 -m colf_mb bench env --device ${DEVICE:-cuda:0} --robot legged --num-envs ${PROFILE_ENVS:-16384} --steps 20 --profile \
    > "$keep/profile_legged.txt" 2>&1; head -16 "$keep/profile_legged.txt"
  stamp "legged profile done"
  ;;
locomotion)
  # stage 1: TRAIN_S s from scratch; stage 2 (TRAIN2_S > 0): the CPU recipe that met the targets, a fine-tune of stage 1's
  # actor with the narrow tracking reward (--tracking-sigma SIGMA2, low lr, critic warm-up), LOCO_ARGS the same
  stages=${LOCO_STAGES:-1 2}
  [ "${TRAIN2_S:-0}" -gt 0 ] || stages=${stages/2/}
  case " $stages " in *" 1 "*)
  timeout $(( ${TRAIN_S:-420} + 120 )) python3 -m colf_mb train-locomotion --device ${DEVICE:-cuda:0} --num-envs ${LOCO_ENVS:-8192} \
    --time-budget-s ${TRAIN_S:-420} --total-steps ${LOCO_STEPS:-2000000000} ${LOCO_ARGS:-} --no-progress --out "$keep/locomotion" > "$keep/locomotion_train.txt" 2>&1; tail -2 "$keep/locomotion_train.txt"
  stamp "locomotion training done"
  ;; esac
  case " $stages " in *" 2 "*)
    timeout $(( TRAIN2_S + 120 )) python3 -m colf_mb train-locomotion --device ${DEVICE:-cuda:0} --num-envs ${LOCO_ENVS:-8192} \
      --time-budget-s $TRAIN2_S --total-steps ${LOCO_STEPS:-2000000000} ${LOCO_ARGS:-} --init-policy "$keep/locomotion/policy.npz" \
      --tracking-sigma ${SIGMA2:-0.05} --init-std ${STD2:-0.45} --lr 1e-4 --critic-warmup 20 --no-progress --out "$keep/locomotion2" \
      > "$keep/locomotion2_train.txt" 2>&1; tail -2 "$keep/locomotion2_train.txt"
    stamp "locomotion stage 2 done"
  ;; esac
  for n in ${LOCO_STUDY-$stages}; do
    st=locomotion${n/1/}
    timeout ${STUDY_S:-150} python3 -m colf_mb study legged --device ${DEVICE:-cuda:0} --trials ${STUDY_TRIALS:-100} --locomotion "$keep/$st/policy.npz" \
      --out "$keep/learned_$st" > "$keep/study_$st.txt" 2>&1; tail -2 "$keep/study_$st.txt"
    cat "$keep"/learned_$st/legged*/tracking.md "$keep"/learned_$st/legged*/pushing.md 2>/dev/null
    stamp "legged study with $st done"
  done
  ;;
train-legged)
  # issue 21: METHODS x SEEDS transport policies trained on the legged robots for WALL s each, in parallel (INIT_FROM=shipped:
  # fine-tuned from the shipped base checkpoints), evaluated on legs (pack_runs), then the transfer study with them
  # SELECT_WORKERS > 0: beside the training, the host's CPU evaluates every SELECT_EVERY-th checkpoint on the selection set
  # (SELECT_TRIALS trials from seed 200, one goal, free) and packs the best three per run (selection/picked/)
  if [ "${SELECT_WORKERS:-0}" -gt 0 ]; then
    mkdir -p "$keep/legged_train/runs"
    OMP_NUM_THREADS=1 python3 -m studies.select_checkpoints "$keep/legged_train/runs" --every ${SELECT_EVERY:-50} --trials ${SELECT_TRIALS:-50} \
      --workers $SELECT_WORKERS --watch --idle-s 900 --pack --out "$keep/selection" > "$keep/selection.txt" 2>&1 &
  fi
  TRAIN_FLAGS="--robot legged ${TRAIN_FLAGS:-}" METHODS="${METHODS:-colf}" SEEDS="${SEEDS:-0 1 2}" WALL=${WALL:-300} TRIALS=${TRIALS:-100} \
    NUM_ENVS=${NUM_ENVS:-4096} bash studies/gpu_train.sh "$keep/legged_train" > "$keep/legged_train.txt" 2>&1; tail -8 "$keep/legged_train.txt"
  stamp "legged training done"
  wait; [ -f "$keep/selection/selection.md" ] && cat "$keep/selection/selection.md"
  first=$(ls -d "$keep"/legged_train/runs/*_seed0 2>/dev/null | paste -sd, -)
  # STUDY_TRIALS=0: no transfer study here (the runs come back in trained_<method>.tgz and are evaluated elsewhere)
  [ -n "$first" ] && [ "${STUDY_TRIALS:-20}" -gt 0 ] && timeout ${STUDY_S:-200} python3 -m colf_mb study transfer --device ${DEVICE:-cuda:0} --trials ${STUDY_TRIALS:-20} \
    --controllers "$(echo ${METHODS:-colf} | tr ' ' ',')" --legged-checkpoints "$first" --out "$keep/transfer" > "$keep/transfer.txt" 2>&1
  tail -1 "$keep/transfer.txt" 2>/dev/null
  stamp "transfer with the legged policies done"
  ;;
esac
# the trained runs' full checkpoints stay on the host (pack_runs's trained_<method>.tgz holds their weights)
tar -C "$keep" --exclude=./legged_train/runs -cf - . | tar -C "$OUT" -xf -
