"""Where and how one-goal trials on legs end (issue 21): one goal, free contact, ground truth, the trot unless told.

Per trial: how it ended (time-out; fall_leader / fall_follower; robot_contact: the robots touched) and whether the box's
final centre is within 0.75 m of the landmark (SR<0.75, as ``colf-mb eval`` scores it). For the leader's falls: its
trunk's distance to the landmark's centre and to the box's centre two steps before, and, for the falls within 0.55 m of
the landmark, the box's distance to the landmark and the cosine between leader-to-landmark and leader-to-box (1: the
landmark stands between the leader and the box, on the same line). Also the policy's command statistics: mean |a| per
axis (vx, vy, wz, after clipping to the action limit 1), mean |a_t - a_{t-1}| per step, the fraction of sign flips of
vx and of commands at the limit; over the 10 steps before each termination, the robot-box contact fraction, the
smallest robot-robot distance, the mean command change and the largest tilt.
ALPHA < 1 low-passes the commands before they reach the robots (c = ALPHA a + (1 - ALPHA) c_prev), a what-if.

Usage (from the repository root): python3 term_diag.py CHECKPOINT TRIALS SEED [LOCOMOTION [ALPHA]]; prints one JSON line.
"""
import json
import sys
from collections import Counter

import torch

from physics.config import EnvConfig
from physics.env import TransportEnv
from rl.policy import LearnedPolicy

torch.set_num_threads(1)
ckpt, n, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
loco = sys.argv[4] if len(sys.argv) > 4 else "trot"
alpha = float(sys.argv[5]) if len(sys.argv) > 5 else 1.0
env = TransportEnv(EnvConfig(num_envs=n, device="cpu", scenario="one_goal", contact="free", seed=seed, robot="legged", locomotion=loco))
env.reset()
pol = LearnedPolicy(ckpt)
obs = env.observe()
pol.reset(env)
goal0 = env.goal_pos[:, 0].clone()
active = torch.ones(n, dtype=torch.bool)
end_step = torch.full((n,), -1)
reason = ["timeout"] * n
final_d = torch.zeros(n)
A, TILT, RR, BC, ACT, LG, LB, LP, BOX = ([] for _ in range(9))
steps = 0
a_prev = None
while active.any() and steps < env.max_episode_steps:
    a_raw = torch.as_tensor(pol.act(env, obs)).clamp(-1, 1)
    a = a_raw if a_prev is None or alpha >= 1 else alpha * a_raw + (1 - alpha) * a_prev
    a_prev = a.clone()
    obs, _, term, trunc, info = env.step(a)
    steps += 1
    rp = env.robot_pose[..., :2]
    A.append(a.clone()); TILT.append(env.robot_tilt.clone()); RR.append((rp[:, 0] - rp[:, 1]).norm(dim=-1))
    BC.append(info["box_contact"].clone()); ACT.append(active.clone())
    LP.append(rp[:, 0].clone()); LG.append((rp - goal0[:, None]).norm(dim=-1)); LB.append((rp - env.object_pose[:, None, :2]).norm(dim=-1))
    done = (term | trunc) & active
    BOX.append(info["object_pose"][:, :2].clone())
    final_d = torch.where(done, (info["object_pose"][:, :2] - goal0).norm(dim=-1), final_d)
    for i in done.nonzero().flatten().tolist():
        end_step[i] = steps
        f = info["fallen"][i]
        if term[i]:
            reason[i] = ("fall_leader" if f[0] else "") + ("fall_follower" if f[1] else "") if f.any() else "robot_contact"
            if info["robots_collided"][i] and f.any():
                reason[i] += "+contact"
    active &= ~done
BOX, LP, LG, LB = torch.stack(BOX), torch.stack(LP), torch.stack(LG), torch.stack(LB)
A, TILT, RR, BC, ACT = torch.stack(A), torch.stack(TILT), torch.stack(RR), torch.stack(BC), torch.stack(ACT)
dA = (A[1:] - A[:-1]).abs()  # [T-1, N, 2, 3]
m = ACT[1:]
out = {"alpha": alpha, "checkpoint": ckpt, "trials": n, "seed": seed, "locomotion": loco}
out["end_reasons"] = dict(Counter(reason))
out["mean_abs_a"] = [round(float(A[ACT][..., k].abs().mean()), 3) for k in range(3)]
out["mean_abs_dA_per_step"] = [round(float(dA[m][:, :, k].mean()), 3) for k in range(3)]
out["frac_steps_sign_flip_vx"] = round(float(((A[1:, ..., 0] * A[:-1, ..., 0]) < 0)[m].float().mean()), 3)
out["frac_at_limit"] = round(float((A[ACT].abs() > 0.99).float().mean()), 3)
pre = {"box_contact_frac": [], "min_rr": [], "mean_dA": [], "max_tilt_deg": []}
idx = [i for i in range(n) if reason[i] != "timeout"]
for i in idx:
    s = int(end_step[i]); lo = max(0, s - 10)
    pre["box_contact_frac"].append(float(BC[lo:s, i].float().mean()))
    pre["min_rr"].append(float(RR[lo:s, i].min()))
    pre["mean_dA"].append(float(dA[max(0, lo - 1):s - 1, i].mean()) if s > 1 else 0.0)
    pre["max_tilt_deg"].append(float(TILT[lo:s, i].max()) * 57.2958)
out["before_termination_10_steps"] = {k: round(sum(v) / max(len(v), 1), 3) for k, v in pre.items()}
out["end_step_terminated_median"] = sorted(int(end_step[i]) for i in idx)[len(idx) // 2] if idx else None
out["min_rr_all_active_median"] = round(float(RR[ACT].median()), 3)
out["control_hz"] = env.cfg.control_hz
ls = [i for i in range(n) if reason[i].startswith("fall_leader")]
if ls:
    out["leader_falls"] = {
        "box_contact_before": round(sum(float(BC[max(0, int(end_step[i]) - 10):int(end_step[i]), i, 0].float().mean()) for i in ls) / len(ls), 3),
        "leader_goal_dist_at_fall": [round(float(LG[int(end_step[i]) - 2, i, 0]), 2) for i in ls],
        "leader_box_dist_at_fall": [round(float(LB[int(end_step[i]) - 2, i, 0]), 2) for i in ls],
        "mean_abs_a_before": [round(sum(float(A[max(0, int(end_step[i]) - 25):int(end_step[i]), i, 0, k].abs().mean()) for i in ls) / len(ls), 3) for k in range(3)]}
if active.any():
    final_d = torch.where(active, (env.object_pose[:, :2] - goal0).norm(dim=-1), final_d)
succ = final_d < 0.75
out["sr_075"] = round(float(succ.float().mean()), 3)
out["sr_075_by_end_reason"] = {r: [int(sum(bool(succ[i]) for i in range(n) if reason[i] == r)), reason.count(r)] for r in set(reason)}
lm = [i for i in ls if float(LG[int(end_step[i]) - 2, i, 0]) <= 0.55]
if lm:
    out["landmark_falls"] = {"count": len(lm), "box_goal_dist": [round(float((BOX[int(end_step[i]) - 1, i] - goal0[i]).norm()), 2) for i in lm]}
    cosb = []
    for i in lm:
        k = int(end_step[i]) - 2
        u = torch.nn.functional.normalize(goal0[i] - LP[k, i], dim=0)
        v = torch.nn.functional.normalize(BOX[k, i] - LP[k, i], dim=0)
        cosb.append(round(float((u * v).sum()), 2))
    out["landmark_falls_cos_goal_box_from_leader"] = cosb
print(json.dumps(out))
