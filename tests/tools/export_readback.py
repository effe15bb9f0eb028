#!/usr/bin/env python3
"""mocap-export's BVH and CSV read back by a reader that shares no code with mocap (this file: plain
Python, its own BVH parser and forward kinematics, written from the BVH format's description): the
x-IMU3 walk (tests/data/xio_lower_body) is imported, fused by mocap-replay and exported with
one BVH frame per posture (--fps 0) in every option; each frame's joint world positions must be the
CSV's postures' within 1 mm. And at --fps 100 the frames are exactly 10 ms apart.

Usage: export_readback.py BIN_DIR DATA_DIR WORK_DIR   (ctest runs it; exit 0 = passed)
"""
import csv
import math
import os
import subprocess
import sys


def parse_bvh(text):
    """Joints (name, parent, offset, channels, is_end) and the frames, per the BVH format."""
    tok = text.split()
    i = 0
    joints = []
    stack = []
    assert tok[i] == "HIERARCHY", "no HIERARCHY"
    i += 1
    while tok[i] != "MOTION":
        t = tok[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": tok[i + 1], "parent": stack[-1] if stack else -1, "offset": None,
                           "channels": [], "end": False})
            i += 2
        elif t == "End":
            assert tok[i + 1] == "Site"
            joints.append({"name": joints[stack[-1]]["name"] + "/end", "parent": stack[-1], "offset": None,
                           "channels": [], "end": True})
            i += 2
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]]["offset"] = [float(x) for x in tok[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tok[i + 1])
            joints[stack[-1]]["channels"] = tok[i + 2:i + 2 + n]
            i += 2 + n
        else:
            raise ValueError("unexpected token " + t)
    assert tok[i + 1] == "Frames:" and tok[i + 3] == "Frame" and tok[i + 4] == "Time:"
    nframes = int(tok[i + 2])
    frame_time = float(tok[i + 5])
    values = [float(x) for x in tok[i + 6:]]
    nch = sum(len(j["channels"]) for j in joints)
    assert len(values) == nframes * nch, (len(values), nframes, nch)
    frames = [values[k * nch:(k + 1) * nch] for k in range(nframes)]
    return joints, frames, frame_time


def mat_mul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(3)) for c in range(3)] for r in range(3)]


def mat_vec(a, v):
    return [sum(a[r][k] * v[k] for k in range(3)) for r in range(3)]


def axis_rot(axis, deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    if axis == "X":
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == "Y":
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def forward(joints, frame):
    """World position of every joint: p = p_parent + R_parent offset, R = R_parent * (the channels'
    rotations in their listed order)."""
    pos, rot = [], []
    k = 0
    for j in joints:
        r = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        t = [0.0, 0.0, 0.0]
        for ch in j["channels"]:
            v = frame[k]
            k += 1
            if ch.endswith("position"):
                t["XYZ".index(ch[0])] = v
            else:
                r = mat_mul(r, axis_rot(ch[0], v))
        if j["parent"] < 0:
            p = [t[a] + j["offset"][a] for a in range(3)]
            rot.append(r)
        else:
            pp, pr = pos[j["parent"]], rot[j["parent"]]
            o = mat_vec(pr, j["offset"])
            p = [pp[a] + o[a] for a in range(3)]
            rot.append(mat_mul(pr, r))
        pos.append(p)
    return pos


def ned_from_bvh(p, unit):
    # BVH: x = the wearer's left (west when facing north), y up, z forward (north). NED: x north,
    # y east, z down.
    return [p[2] * unit, -p[0] * unit, -p[1] * unit]


HUMANOID = {"pelvis": "Hips", "chest": "Spine", "head": "Head", "l_upper_arm": "LeftArm", "l_forearm": "LeftForeArm",
            "l_hand": "LeftHand", "r_upper_arm": "RightArm", "r_forearm": "RightForeArm", "r_hand": "RightHand",
            "l_thigh": "LeftUpLeg", "l_shank": "LeftLeg", "l_foot": "LeftFoot", "r_thigh": "RightUpLeg",
            "r_shank": "RightLeg", "r_foot": "RightFoot"}


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("FAILED: %s exited %d\n%s%s" % (" ".join(cmd), r.returncode, r.stdout, r.stderr))


def main():
    bin_dir, data_dir, work = sys.argv[1:4]
    os.makedirs(work, exist_ok=True)
    log = os.path.join(work, "walk.lcmlog")
    run([bin_dir + "/mocap-import", "--xio", data_dir + "/xio_lower_body", "-w", "walker", "-o", log, "-q"])
    run([bin_dir + "/mocap-replay", log, "-o", work + "/replay", "--set", "capture_after=1", "--no-render", "--no-bvh",
         "--no-csv", "-q"])
    postures = work + "/replay/postures.lcmlog"
    csv_path = work + "/postures.csv"
    worst = 0.0
    checked = 0
    for names in ("humanoid", "mocap"):
        for rest in ("tpose", "reference"):
            for units in ("m", "cm"):
                bvh = "%s/walker_%s_%s_%s.bvh" % (work, names, rest, units)
                run([bin_dir + "/mocap-export", "-i", postures, "--bvh", bvh, "--csv", csv_path, "--fps", "0",
                     "--names", names, "--rest", rest, "--units", units])
                joints, frames, _ = parse_bvh(open(bvh).read())
                index = {j["name"]: n for n, j in enumerate(joints)}
                ends = [j["name"] for j in joints if j["end"]]
                assert sorted(ends) == sorted(
                    (HUMANOID[s] if names == "humanoid" else s) + "/end"
                    for s in ("head", "l_hand", "r_hand", "l_foot", "r_foot")), ends
                rows = [r for r in csv.reader(l for l in open(csv_path) if not l.startswith("#"))]
                header, rows = rows[0], rows[1:]
                col = {h: n for n, h in enumerate(header)}
                # The CSV's postures in order, 15 rows each.
                postures_rows = [rows[k:k + 15] for k in range(0, len(rows), 15)]
                assert len(postures_rows) == len(frames), (len(postures_rows), len(frames))
                unit = 1.0 if units == "m" else 0.01
                for f, prow in list(zip(frames, postures_rows))[::25]:
                    pos = forward(joints, f)
                    for r in prow:
                        seg = r[col["segment"]]
                        name = HUMANOID[seg] if names == "humanoid" else seg
                        p = ned_from_bvh(pos[index[name]], unit)
                        q = [float(r[col[c]]) for c in ("in_x", "in_y", "in_z")]
                        worst = max(worst, math.dist(p, q))
                        if name + "/end" in index:
                            p = ned_from_bvh(pos[index[name + "/end"]], unit)
                            q = [float(r[col[c]]) for c in ("out_x", "out_y", "out_z")]
                            worst = max(worst, math.dist(p, q))
                        checked += 1
    print("BVH joint positions against the CSV, 8 option sets, %d joint frames: worst %.3f mm" % (checked, 1000 * worst))
    if worst > 1e-3:
        sys.exit("FAILED: a joint %.3f mm from the posture's" % (1000 * worst))
    # At a fixed rate: frames exactly 1/fps apart.
    bvh = work + "/walker_100.bvh"
    run([bin_dir + "/mocap-export", "-i", postures, "--bvh", bvh, "--fps", "100"])
    _, frames, frame_time = parse_bvh(open(bvh).read())
    if abs(frame_time - 0.01) > 1e-9 or len(frames) < 1500:
        sys.exit("FAILED: --fps 100 gave %d frames of %.7f s" % (len(frames), frame_time))
    print("--fps 100: %d frames of %.7f s" % (len(frames), frame_time))
    print("1 passed, 0 failed")


if __name__ == "__main__":
    main()
