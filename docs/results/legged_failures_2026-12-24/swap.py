"""Diagnostic (issue 21): one checkpoint's leader actor with another checkpoint's follower actor, on legs, one goal,
free contact, ground truth; each actor reads its own observation source. Usage: swap.py LEADER_CKPT FOLLOWER_CKPT TRIALS SEED"""
import json, sys, time
import torch
from colf_mb.evaluation import evaluate
from rl.policy import ActorPair, LearnedPolicy

torch.set_num_threads(1)
lead_ck, fol_ck, trials, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])

t = time.time()
r = evaluate(ActorPair(LearnedPolicy(lead_ck), LearnedPolicy(fol_ck)), scenario="one_goal", trials=trials, contact="free",
             seed=seed, robot="legged")
print(json.dumps({"leader": lead_ck, "follower": fol_ck, "trials": trials, "seed": seed, **{k: r[k] for k in
      ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided", "terminated")}, "wall_s": round(time.time() - t)}))
