import json, time, torch
torch.set_num_threads(1)
from colf_mb.jsonout import dumps
from colf_mb.perception.benchmarks import perception_throughput, range_error
from colf_mb.perception.camera import camera_spec
from colf_mb.perception.grounding import make_grounder
g = make_grounder("builtin")
out = open("/tmp/camcpu/error.jsonl", "a")
for d in (3.0, 5.0):
    for target in ("object", "goal"):
        t = time.time()
        r = range_error(d, 64, target, "one_goal", 0, grounder=g, spec=camera_spec("paper"))
        r["wall_s"] = time.time() - t
        out.write(dumps(r) + "\n"); out.flush()
        print("paper", target, d, round(r["median_error_m"], 3), round(r["p90_error_m"], 3), r["detection_rate"], round(r["wall_s"], 1), flush=True)
cost = open("/tmp/camcpu/cost.jsonl", "a")
for camera, n, steps in (("fast", 16, 50), ("fast", 128, 20), ("paper", 16, 3), ("paper", 128, 1)):
    r = perception_throughput(n, steps, camera=camera)
    cost.write(dumps(r) + "\n"); cost.flush()
    print("cost", camera, n, steps, round(r["perception_env_steps_per_s"], 3), round(r["oracle_env_steps_per_s"]), flush=True)
