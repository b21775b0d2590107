"""Per-trial distances of the box to its landmark on legs (one goal, free, ground truth), at 0, 25, 50, 75 % and the end of the
episode. Usage: python3 trace.py CHECKPOINT TRIALS SEED [EPISODE_LENGTH_S]. Output of colf_legged 50 100: trace_colf_legged_50_s100.txt"""
import sys, torch, numpy as np
from rl.policy import LearnedPolicy
from colf_mb.evaluation import evaluate
torch.set_num_threads(1)
ck, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
r = evaluate(LearnedPolicy(ck), scenario="one_goal", trials=trials, contact="free", seed=seed, robot="legged", record=True, **({"episode_length_s": float(sys.argv[4])} if len(sys.argv) > 4 else {}))
ro = r["rollout"]
g = ro.goal_pos[:, 0]  # one goal
ot = ro.object_traj  # [T, N, >=2]
d = (ot[..., :2] - g[None]).norm(dim=-1)  # [T, N]
T = d.shape[0]
print("T", T, "keys", {k: r[k] for k in ("sr_075", "fallen", "robots_collided", "terminated")})
fin = ro.final_distance
for i in range(trials):
    di = d[:, i].numpy()
    # reach@: the first step at which the box was within 0.75 m (-1: never)
    reach = np.argmax(di < 0.75) if (di < 0.75).any() else -1
    print(i, f"d0 {di[0]:.2f} d25% {di[T//4]:.2f} d50% {di[T//2]:.2f} d75% {di[3*T//4]:.2f} end {di[-1]:.2f} min {di.min():.2f} fin {fin[i]:.2f} fall {int(ro.fallen[i])} coll {int(ro.robots_collided[i])} term {int(ro.terminated[i])} reach@{reach}")
