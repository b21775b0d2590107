#!/usr/bin/env bash
# second pool, started on the device 11:42 UTC beside driver.sh's pool (4 workers each, 8 in all): driver.sh's one-goal
# cells and its leader-oracle cells of trial seeds 1-2, which its own pool would have reached only after the device
# time had run out (108 s a cell with 4 workers, 130-170 s with 8). Its files went to evals2/ (copied into evals/ here);
# driver.sh's pool had started two of these cells itself when the files were fetched (empty there, not kept).
export PYTHONPATH=/tmp/site:/tmp/repo PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
cd /tmp/repo; R=/tmp/colf-gpu/r; mkdir -p $R/evals2
for j in "colf_legged one_goal perceive 0" "mappo_aac_legged one_goal perceive 0" "colf_legged one_goal perceive 1" "mappo_aac_legged one_goal perceive 1" "colf_legged one_goal perceive 2" "mappo_aac_legged one_goal perceive 2" "mappo_aac_legged two_goal oracle 2" "colf_legged two_goal oracle 2" "mappo_aac_legged two_goal oracle 1" "colf_legged two_goal oracle 1"; do echo "$j --robot legged --contact free --perception builtin --json"; done | xargs -P 4 -L1 bash -c 'out=$0/evals2/$1_$2_leader-$3_seed$4_100.json; a=$(date +%s); python3 -m colf_mb eval --checkpoint $1 ${@:5} --scenario $2 --leader-perception $3 --trials 100 --seed $4 --device cuda:0 > $out 2> $out.err; echo "pool2 $1 $2 $3 seed $4 rc=$? $(( $(date +%s) - a )) s" >> $0/log.txt' $R
