"""The closed-loop table of colf_mb/perception/README.md from eval_colf_perception.jsonl (run.py). Run from
the repository root: python3 docs/results/perception_closed_loop_cpu_2026-12-22/make_table.py"""
import json
from pathlib import Path

rows = [json.loads(line) for line in open(Path(__file__).parent / "eval_colf_perception.jsonl")]
by = {(r["scenario"], r["perception_mode"]): r for r in rows}
print("| scenario | trials | ground truth SR<0.65 / SR<0.75 / OGD [m] | perceived SR<0.65 / SR<0.75 / OGD [m] | SR+0.20 truth / perceived "
      "| object detected / held / searching | goal detected / held / searching |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for scenario in dict.fromkeys(r["scenario"] for r in rows):
    t, p = by.get((scenario, "oracle")), by.get((scenario, "builtin"))
    if not (t and p):
        continue
    cell = lambda r: f"{r['sr_065']:.2f} / {r['sr_075']:.2f} / {r['ogd_mean']:.3f}"  # noqa: E731
    plus = f"{t['sr_min_plus_020']:.2f} / {p['sr_min_plus_020']:.2f}" if "sr_min_plus_020" in t else "-"
    frac = lambda g: " / ".join(f"{p['perception'][g][k]:.2f}" for k in ("detected", "held", "searching"))  # noqa: E731
    print(f"| {scenario} | {t['trials']} | {cell(t)} | {cell(p)} | {plus} | {frac('object')} | {frac('goal')} |")
errors = [(r["scenario"], r["perception"]["object_error_median_m"], r["perception"]["goal_error_median_m"],
           r["perception"]["goal_nearest_error_median_m"]) for r in rows if r["perception_mode"] == "builtin"]
print()
for s, o, g, gn in errors:
    print(f"{s}: object {o:.2f} m, goal {g:.2f} m (nearest landmark {gn:.2f} m)")
