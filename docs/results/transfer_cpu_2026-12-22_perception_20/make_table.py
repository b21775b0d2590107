"""Build docs/results.md's transfer-under-perception table from this folder's transfer.csv files (A: the
four controllers of the second process, B: lf_mpc, linear_mpc, colf) and the ground-truth cells of the
transfer table in docs/results.md (20 trials, same seeds). Run from the repository root:
python3 docs/results/transfer_cpu_2026-12-22_perception_20/make_table.py"""
import csv
import re
import sys
from pathlib import Path

here = Path(__file__).parent
order = ["lf_mpc", "centralised_mpc", "linear_mpc", "ff_leader_follower", "colf", "colf_no_ce", "mappo_aac"]
rows = {}
for part in ("A", "B"):
    for r in csv.DictReader(open(here / part / "transfer.csv")):
        rows[(r["controller"], r["robot"], r["contact"], r["scenario"])] = r
gt = {}
text = Path("docs/results.md").read_text().split("## `transfer`: base to legged")[1]
for line in text.splitlines():
    m = re.match(r"\| (\w+) \| (attached|free) \| (one_goal|two_goal) \| ([\d.]+) \[[^|]*\| ([\d.]+) \[", line)
    if m and (m[1], m[2], m[3]) not in gt:
        gt[(m[1], m[2], m[3])] = (m[4], m[5])


def sr(r):
    return f"{float(r['sr_065']):.2f} [{float(r['sr_065_lo']):.2f}, {float(r['sr_065_hi']):.2f}]"


out = ["| controller | contact | scenario | ground truth base / legged | perception base | perception legged | "
       "falls legged | object error base / legged [m] | searching base / legged |",
       "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
for c in order:
    for scenario in ("one_goal", "two_goal"):
        for contact in ("attached", "free"):
            b, l = rows[(c, "base", contact, scenario)], rows[(c, "legged", contact, scenario)]
            g = gt[(c, contact, scenario)]
            out.append(f"| {c} | {contact} | {scenario} | {g[0]} / {g[1]} | {sr(b)} | {sr(l)} | {float(l['fallen']):.2f} | "
                       f"{float(b['object_error_median_m']):.2f} / {float(l['object_error_median_m']):.2f} | "
                       f"{float(b['object_searching']):.2f} / {float(l['object_searching']):.2f} |")
print("\n".join(out))
missing = [k for k in gt if k[0] in order and (k[0], "base") + k[1:] not in rows]
print(f"ground-truth cells {len(gt)}, perception rows {len(rows)}, missing {missing}", file=sys.stderr)
