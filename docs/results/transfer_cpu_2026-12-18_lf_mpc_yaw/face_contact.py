# Where the box stops against the landmark, by its misalignment. A square box (half side h = 0.295 m)
# whose face normal is theta off the line to a cylinder of radius r = 0.3 m touches it face-on at a
# centre distance D = (h + r) / cos(theta) while the touching point stays on the face (D sin(theta) <= h,
# theta up to about 28 deg here), else corner-first. SR<0.65 needs D < 0.65: theta < acos(0.595 / 0.65)
# = 23.7 deg. Usage: python3 face_contact.py one_goal_seed2_100_trace.json (rows of yaw_trace.py).
import json, math, sys
H, R = 0.295, 0.3


def contact_distance(theta: float) -> float:
    """Centre distance [m] at which the box, turned theta [rad] (folded into [0, pi/4]), touches the cylinder."""
    face = (H + R) / math.cos(theta)
    if face * math.sin(theta) <= H:
        return face
    phi = math.pi / 4 - theta  # the corner's angle from the line of centres
    c = H * math.sqrt(2.0)
    return c * math.cos(phi) + math.sqrt(R * R - (c * math.sin(phi)) ** 2)


rows = json.load(open(sys.argv[1]))["rows"]
print(f"critical misalignment for 0.65 m: {math.degrees(math.acos((H + R) / 0.65)):.1f} deg")
print("| misalignment [deg] | trials | SR<0.65 |")
print("| --- | --- | --- |")
for lo, hi in ((0, 10), (10, 20), (20, 23.7), (23.7, 30), (30, 45.1)):
    s = [x for x in rows if lo <= x["misalign_deg"] < hi]
    print(f"| {lo}-{hi} | {len(s)} | {sum(x['d'] < 0.65 for x in s)} |")
print("\nfailures: env, final d, misalignment, contact distance D, |d - D|, fallen")
for x in rows:
    if x["d"] >= 0.65:
        D = contact_distance(math.radians(x["misalign_deg"]))
        print(x["env"], x["d"], x["misalign_deg"], round(D, 3), round(abs(x["d"] - D), 3), x["fallen"])
