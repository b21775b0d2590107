"""The table of docs/results.md "How the legged policies fail" from the term_diag.py outputs in this folder
(<checkpoint>_s<seed>.json). A leader fall "at the landmark" has the leader's trunk within 0.55 m of the landmark's
centre (radius 0.3 m, so within about 0.25 m of its surface; the robot's head reaches 0.275 m), "beside the box" within
0.55 m of the box centre (half-width 0.295 m) and not at the landmark."""
import json
import sys
from pathlib import Path

# optional: python3 make_table.py FOLDER NAME [NAME ...] (files FOLDER/NAME_s<seed>.json)
here = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent
names = sys.argv[2:] or ("colf_legged", "colf_no_ce_legged", "mappo_aac_legged")
rows = []
for name in names:
    files = sorted(here.glob(f"{name}_s*.json"))
    if not files:
        continue
    tot = {"trials": 0, "succ": 0, "timeout": 0, "timeout_fail": 0, "lm": 0, "lm_succ": 0, "box": 0, "other_fall": 0, "follower": 0, "contact": 0}
    for f in files:
        d = json.loads(f.read_text())
        tot["trials"] += d["trials"]
        tot["succ"] += round(d["sr_075"] * d["trials"])
        by = d["sr_075_by_end_reason"]
        tot["timeout"] += by.get("timeout", [0, 0])[1]
        tot["timeout_fail"] += by.get("timeout", [0, 0])[1] - by.get("timeout", [0, 0])[0]
        tot["contact"] += sum(v[1] for k, v in by.items() if "contact" in k)
        lf = d.get("leader_falls", {})
        g, b = lf.get("leader_goal_dist_at_fall", []), lf.get("leader_box_dist_at_fall", [])
        lm = [x <= 0.55 for x in g]
        tot["lm"] += sum(lm)
        tot["lm_succ"] += sum(1 for x in d.get("landmark_falls", {}).get("box_goal_dist", []) if x < 0.75)
        tot["box"] += sum(1 for x, y in zip(g, b) if x > 0.55 and y <= 0.55)
        tot["follower"] += sum(v[1] for k, v in by.items() if k.startswith("fall_follower"))
        tot["other_fall"] += len(g) - sum(lm) - sum(1 for x, y in zip(g, b) if x > 0.55 and y <= 0.55)
    t = tot["trials"]
    rows.append(f"| {name} | {len(files)} x {t // len(files)} | {tot['succ'] / t:.2f} | {tot['timeout'] / t:.2f} ({tot['timeout_fail'] / t:.2f}) | "
                f"{tot['lm'] / t:.2f} ({tot['lm_succ'] / t:.2f}) | {tot['box'] / t:.2f} | {tot['other_fall'] / t:.2f} | {tot['follower'] / t:.2f} | {tot['contact'] / t:.2f} |")
print("| checkpoint | trials | SR<0.75 | time-out (of which failed) | leader falls at the landmark (box already within 0.75 m) | leader falls beside the box | leader falls elsewhere | follower falls | robot contact |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
print("\n".join(rows))
