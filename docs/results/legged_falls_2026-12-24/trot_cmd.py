"""Does the trot itself drop the leader under the commands the policies give? (issue 21) 54 one-goal starts (seed 5),
the follower standing (zero command), the leader 10 s (500 steps at 50 Hz) under corner commands from {-1, 0, 1}^3
(vx, vy, wz at the action limits): MODE const holds corner k % 27 all along (two starts each), MODE switch draws a new
corner every HOLD steps. Prints the leader's fall rate, the fraction that touched the box, and the falls without a touch.
Usage (from the repository root): python3 trot_cmd.py MODE HOLD [LOCOMOTION]"""
import sys, json, itertools, torch
from physics.config import EnvConfig
from physics.env import TransportEnv
torch.set_num_threads(1)
mode = sys.argv[1]; hold = int(sys.argv[2]); loco = sys.argv[3] if len(sys.argv) > 3 else "trot"
combos = torch.tensor(list(itertools.product([-1.0, 0.0, 1.0], repeat=3)))  # 27
n = 54
env = TransportEnv(EnvConfig(num_envs=n, device="cpu", scenario="one_goal", contact="free", seed=5, robot="legged", locomotion=loco))
env.reset()
g = torch.Generator().manual_seed(0)
fell = torch.zeros(n, dtype=torch.bool); touched = torch.zeros(n, dtype=torch.bool); active = torch.ones(n, dtype=torch.bool)
a = torch.zeros(n, 2, 3)
for t in range(500):
    if mode == "const":
        a[:, 0] = combos[torch.arange(n) % 27]
    elif t % hold == 0:  # random switch among the 27 corners every `hold` steps
        a[:, 0] = combos[torch.randint(0, 27, (n,), generator=g)]
    obs, r, term, trunc, info = env.step(a)
    fell |= info["fallen"][:, 0] & active
    touched |= info["box_contact"][:, 0] & active
    active &= ~(term | trunc)
res = {"mode": mode, "hold": hold, "loco": loco, "leader_fall_rate": round(float(fell.float().mean()), 3), "touched_box": round(float(touched.float().mean()), 3), "fall_no_touch": round(float((fell & ~touched).float().mean()), 3)}
if mode == "const":
    res["falls_by_combo"] = {str(combos[k].tolist()): int(fell[k::27].sum()) for k in range(27) if fell[k::27].any()}
print(json.dumps(res))
