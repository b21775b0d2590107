import json, sys, time
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.lf_mpc import LfMPC
trials = int(sys.argv[1]); seed = int(sys.argv[2])
for spec in sys.argv[3:]:
    kw = {k: float(v) for k, v in (kv.split("=") for kv in spec.split(","))} if spec != "default" else {}
    t0 = time.perf_counter()
    r = evaluate(LfMPC(options=kw), "two_goal", trials, contact="attached", seed=seed, record=True, robot="legged", episode_length_s=20.0)
    d = correct_goal_distance(r["rollout"])
    print(json.dumps({"spec": spec, "seed": seed, "trials": trials, "sr_065": float((d < 0.65).float().mean()), "ogd": round(float(d.mean()), 3), "fallen": r["fallen"], "wall_s": round(time.perf_counter() - t0),
                      "d": sorted(round(x, 2) for x in d.tolist())}), flush=True)
