#!/usr/bin/env python3
"""mocap's attitude estimator against VQF (Laidig & Seel 2023, the `vqf` package from pip: its C++
core through VQF.updateBatch), on the same BROAD trials, scored the same way and timed in the same
run. `vqf` is not a dependency of mocap: `pip install vqf` for this tool only.

Accuracy: VQF runs every trial 9D and 6D with its defaults (its sampling time from the trial's
stamps); its quaternions (body to ENU, BROAD's frame) go to `mocap-filter-eval --from`, which
scores them exactly as it scores mocap's own (BROAD's metric: RMSE over the movement samples).
Speed: VQF.updateBatch over trial 06 (56 380 samples, the input mocap-bench-filter uses), ns per
sample, against mocap-bench-filter's BM_Estimator9D / 6D on that trial, interleaved, repeated.

  python3 tools/compare_vqf.py [--data ../shared/data/broad] [--out vqf_out] [--bin build/bin]

Writes OUT/<trial>.9d.csv / .6d.csv (VQF's output), OUT/vqf.json and OUT/mocap.json
(mocap-filter-eval's figures), OUT/vqf.png, OUT/comparison.json; prints both tables and the
per-trial comparison.
"""
import argparse
import gzip
import json
import os
import subprocess
import sys
import time

import numpy as np


def load(path):
    with gzip.open(path, "rt") as f:
        next(f)
        a = np.loadtxt(f, delimiter=",")
    return a[:, 0], np.ascontiguousarray(a[:, 1:4]), np.ascontiguousarray(a[:, 4:7]), np.ascontiguousarray(a[:, 7:10])


def trials(data):
    names = sorted(n[: -len(".csv.gz")] for n in os.listdir(data) if n.endswith(".csv.gz") and not n.endswith(".truth.csv.gz"))
    if not names:
        sys.exit("compare_vqf: no trials in " + data)
    return names


def run_vqf(t, gyr, acc, mag):
    from vqf import VQF
    ts = float(np.median(np.diff(t)))
    q9 = VQF(ts).updateBatch(gyr, acc, mag)["quat9D"]
    q6 = VQF(ts).updateBatch(gyr, acc)["quat6D"]
    return q9, q6


def write(path, t, q):
    with open(path, "w") as f:
        f.write("t,qw,qx,qy,qz\n")
        for ti, qi in zip(t, q):
            f.write("%.6f,%.9f,%.9f,%.9f,%.9f\n" % (ti, qi[0], qi[1], qi[2], qi[3]))


def vqf_ns_per_sample(t, gyr, acc, mag, reps):
    from vqf import VQF
    ts = float(np.median(np.diff(t)))
    out = {}
    for name, m in (("9D", mag), ("6D", None)):
        best = []
        for _ in range(reps):
            v = VQF(ts)
            t0 = time.perf_counter()
            if m is None:
                v.updateBatch(gyr, acc)
            else:
                v.updateBatch(gyr, acc, m)
            best.append((time.perf_counter() - t0) * 1e9 / len(t))
        out[name] = sorted(best)[len(best) // 2]
    return out


def mocap_ns_per_sample(bin_dir, data):
    env = dict(os.environ, MOCAP_BROAD_DIR=data)
    r = subprocess.run([os.path.join(bin_dir, "mocap-bench-filter"), "--benchmark_filter=BM_Estimator(9|6)D$",
                        "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true", "--benchmark_format=json"],
                       env=env, capture_output=True, text=True, check=True)
    out = {}
    for b in json.loads(r.stdout)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            out["9D" if "9D" in b["run_name"] else "6D"] = b["cpu_time"]  # ns per update
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="../shared/data/broad")
    ap.add_argument("--out", default="vqf_out")
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--reps", type=int, default=5, help="timing repetitions of each side, interleaved (default 5)")
    a = ap.parse_args()
    try:
        import vqf  # noqa: F401
    except ImportError:
        sys.exit("compare_vqf: the vqf package is missing: pip install vqf")
    os.makedirs(a.out, exist_ok=True)
    names = trials(a.data)
    for i, n in enumerate(names):
        print("\r[%2d/%d] VQF on %s" % (i + 1, len(names), n), end="", file=sys.stderr, flush=True)
        t, gyr, acc, mag = load(os.path.join(a.data, n + ".csv.gz"))
        q9, q6 = run_vqf(t, gyr, acc, mag)
        write(os.path.join(a.out, n + ".9d.csv"), t, q9)
        write(os.path.join(a.out, n + ".6d.csv"), t, q6)
    print(file=sys.stderr)
    ev = os.path.join(a.bin, "mocap-filter-eval")
    subprocess.run([ev, "--data", a.data, "--from", a.out, "--label", "vqf", "--json", os.path.join(a.out, "vqf.json"),
                    "--png", os.path.join(a.out, "vqf.png")], check=True)
    subprocess.run([ev, "--data", a.data, "--json", os.path.join(a.out, "mocap.json"), "--png", ""], check=True)
    v = json.load(open(os.path.join(a.out, "vqf.json")))
    m = json.load(open(os.path.join(a.out, "mocap.json")))
    print("\n%-46s %9s %9s %7s | %9s %9s" % ("trial (9D total, 6D inclination, deg)", "mocap 9D", "VQF 9D", "ratio", "mocap 6D", "VQF 6D"))
    rows = []
    for tm, tv in zip(m["trials"], v["trials"]):
        r = tm["total_9d"] / tv["total_9d"]
        rows.append({"trial": tm["name"], "mocap_9d": tm["total_9d"], "vqf_9d": tv["total_9d"], "mocap_6d_incl": tm["inclination_6d"],
                     "vqf_6d_incl": tv["inclination_6d"]})
        print("%-46s %9.3f %9.3f %7.2f | %9.3f %9.3f" % (tm["name"], tm["total_9d"], tv["total_9d"], r, tm["inclination_6d"], tv["inclination_6d"]))
    # Speed, interleaved: VQF, mocap, VQF, mocap ...
    t, gyr, acc, mag = load(os.path.join(a.data, "06_undisturbed_fast_rotation_A.csv.gz"))
    vq, mo = [], []
    for _ in range(2):
        vq.append(vqf_ns_per_sample(t, gyr, acc, mag, a.reps))
        mo.append(mocap_ns_per_sample(a.bin, a.data))
    speed = {}
    for d in ("9D", "6D"):
        vv = sorted(x[d] for x in vq)[0]
        mm = sorted(x[d] for x in mo)[0]
        speed[d] = {"vqf_ns": vv, "mocap_ns": mm, "ratio": mm / vv}
        print("speed %s on trial 06 (%d samples): mocap %.0f ns, VQF %.0f ns per sample: %.2fx VQF's cost" % (d, len(t), mm, vv, mm / vv))
    gm, gv = m["groups"][0], v["groups"][0]
    print("mean over %d trials: 9D total mocap %.3f / VQF %.3f deg; 9D inclination %.3f / %.3f; 6D inclination %.3f / %.3f"
          % (gm["trials"], gm["total_9d"], gv["total_9d"], gm["inclination_9d"], gv["inclination_9d"], gm["inclination_6d"], gv["inclination_6d"]))
    json.dump({"trials": rows, "groups": {"mocap": m["groups"], "vqf": v["groups"]}, "speed": speed},
              open(os.path.join(a.out, "comparison.json"), "w"), indent=2)


if __name__ == "__main__":
    main()
