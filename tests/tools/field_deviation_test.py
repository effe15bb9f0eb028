#!/usr/bin/env python3
"""tools/field_deviation.py measures what it says (ctest Tools.FieldDeviationMeasuresTheField).

A trial written here in BROAD's format: a sensor turned through random orientations in a uniform
field, which turns by 10 deg about the vertical half-way through the movement (a magnetometer
reading made from the field and the true orientation, with noise). The tool must report the
angle's RMS from the start (10 / sqrt(2) = 7.07 deg), its spread (5 deg), no change of magnitude
or dip; with the field left uniform, none of them. With `with-suite` (the benchmarks built), the
stress suite's uniform class (slow) against its gradient class, written by mocap-bench-stress:
the gradient's field moves, the uniform one's does not.

Usage: field_deviation_test.py REPO_DIR WORK_DIR [with-suite BIN_DIR]
"""
import gzip, json, math, os, shutil, subprocess, sys

import numpy as np


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def quat_mul(a, b):
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=1)


def rotate_inverse(q, v):
    qc = q * np.array([1, -1, -1, -1])
    p = np.concatenate([np.zeros((len(v), 1)), v], axis=1)
    return quat_mul(quat_mul(qc, p), q)[:, 1:]


def write_trial(d, name, turn_deg):
    rng = np.random.default_rng(7)
    fs, n = 100.0, 6000
    t = np.arange(n) / fs
    # orientation: a smooth random rotation (sum of sines of the rotation vector), still for 10 s
    rv = np.zeros((n, 3))
    for j in range(3):
        for f, a, ph in zip(rng.uniform(0.05, 0.4, 4), rng.uniform(0.2, 0.6, 4), rng.uniform(0, 6.3, 4)):
            rv[:, j] += a * np.sin(2 * math.pi * f * (t - 10) + ph) - a * math.sin(ph)
    rv[t < 10] = 0
    ang = np.linalg.norm(rv, axis=1, keepdims=True)
    axis = np.where(ang > 0, rv / np.maximum(ang, 1e-12), [1, 0, 0])
    q = np.concatenate([np.cos(ang / 2), axis * np.sin(ang / 2)], axis=1)
    movement = (t >= 10).astype(int)
    # ENU field: 15 uT north, 40 uT down; turned about the vertical after t = 35 s
    b = np.tile([0.0, 15.0, -40.0], (n, 1))
    late = t >= 35
    c, s = math.cos(math.radians(turn_deg)), math.sin(math.radians(turn_deg))
    b[late] = np.stack([c * b[late, 0] - s * b[late, 1], s * b[late, 0] + c * b[late, 1], b[late, 2]], axis=1)
    mag = rotate_inverse(q, b) + rng.normal(0, 0.3, (n, 3))
    acc = rotate_inverse(q, np.tile([0, 0, 9.81], (n, 1)))
    with gzip.open(os.path.join(d, name + ".csv.gz"), "wt") as f:
        f.write("t,gx,gy,gz,ax,ay,az,mx,my,mz\n")
        for i in range(n):
            f.write("%.4f,0,0,0,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n" % (t[i], *acc[i], *mag[i]))
    with gzip.open(os.path.join(d, name + ".truth.csv.gz"), "wt") as f:
        f.write("t,qw,qx,qy,qz,movement\n")
        for i in range(n):
            f.write("%.4f,%.9f,%.9f,%.9f,%.9f,%d\n" % (t[i], *q[i], movement[i]))


def run_tool(repo, d, js, *extra):
    r = subprocess.run([sys.executable, os.path.join(repo, "tools", "field_deviation.py"), d, "--json", js, *extra],
                       capture_output=True, text=True)
    print(r.stdout)
    if r.returncode != 0:
        fail("field_deviation.py failed: " + r.stderr)
    return {x["name"]: x for x in json.load(open(js))["trials"]}


def main():
    repo, work = sys.argv[1:3]
    shutil.rmtree(work, ignore_errors=True)
    d = os.path.join(work, "synthetic")
    os.makedirs(d)
    write_trial(d, "turned", 10.0)
    write_trial(d, "uniform", 0.0)
    f = run_tool(repo, d, os.path.join(work, "synthetic.json"))
    tu, un = f["turned"], f["uniform"]
    want_off = 10.0 * math.sqrt(25.0 / 50.0)  # half of the movement (25 of its 50 s) turned by 10 deg
    if abs(tu["off_start_deg"] - want_off) > 0.3:
        fail(f"turned: off start {tu['off_start_deg']:.3f}, want {want_off:.3f}")
    if abs(tu["spread_deg"] - 5.0) > 0.3:
        fail(f"turned: spread {tu['spread_deg']:.3f}, want 5")
    if tu["magnitude_change_pct"] > 0.5 or tu["dip_change_deg"] > 0.3:
        fail(f"turned: magnitude {tu['magnitude_change_pct']:.3f} % / dip {tu['dip_change_deg']:.3f} deg changed")
    if un["off_start_deg"] > 0.3 or un["spread_deg"] > 0.3:
        fail(f"uniform: off {un['off_start_deg']:.3f} spread {un['spread_deg']:.3f} deg")
    # every sample (no window): the noise shows, the turn still does
    f0 = run_tool(repo, d, os.path.join(work, "synthetic0.json"), "--window", "0", "turned")
    if set(f0) != {"turned"} or abs(f0["turned"]["off_start_deg"] - want_off) > 0.5:
        fail(f"--window 0 / prefix: {f0}")
    print("OK: synthetic field")
    if len(sys.argv) > 4 and sys.argv[3] == "with-suite":
        s = os.path.join(work, "suite")
        r = subprocess.run([os.path.join(sys.argv[4], "mocap-bench-stress"), "-n", "2", "--scale", "0.25", "--write", s,
                            "slow", "gradient"], capture_output=True, text=True)
        if r.returncode != 0:
            fail("mocap-bench-stress --write failed: " + r.stderr)
        g = run_tool(repo, s, os.path.join(work, "suite.json"))
        slow = max(v["spread_deg"] for k, v in g.items() if k.startswith("slow"))
        grad = min(v["spread_deg"] for k, v in g.items() if k.startswith("gradient"))
        if not slow < 0.5 or not grad > 3 * slow:
            fail(f"suite: slow spread up to {slow:.3f}, gradient from {grad:.3f} deg")
        print("OK: the suite's uniform field stays, its gradient moves")


if __name__ == "__main__":
    main()
