#!/usr/bin/env python3
"""mocap's attitude estimator against VQF (Laidig & Seel 2023, the `vqf` package from pip: its C++
core through VQF.updateBatch), on the same BROAD trials, scored the same way and timed in the same
run. `vqf` is not a dependency of mocap: `pip install vqf` for this tool only.

Accuracy: VQF runs every trial 9D and 6D with its defaults (its sampling time from the trial's
stamps); its quaternions (body to ENU, BROAD's frame) go to `mocap-filter-eval --from`, which
scores them exactly as it scores mocap's own (BROAD's metric: RMSE over the movement samples).
Speed: VQF.updateBatch over trial 06 (56 380 samples, the input mocap-bench-filter uses), ns per
sample, against mocap-bench-filter's BM_Estimator9D / 6D on that trial, in rounds (VQF, then mocap,
seconds apart): the ratio is the median of the rounds' ratios, each measured under one load.
--instructions adds callgrind's instruction counts per update of both (the same on a busy machine).

  python3 tools/compare_vqf.py [--data ../shared/data/broad] [--out vqf_out] [--bin build/bin]

Writes OUT/<trial>.9d.csv / .6d.csv (VQF's output), OUT/vqf.json and OUT/mocap.json
(mocap-filter-eval's figures), OUT/vqf.png, OUT/comparison.json; prints both tables and the
per-trial comparison.
"""
import argparse
import gzip
import json
import os
import shutil
import subprocess
import sys
import tempfile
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


SPEED_TRIAL = "06_undisturbed_fast_rotation_A"


def instructions(bin_dir, data, n_samples):
    """Instructions per 9D update of each filter on the speed trial, counted by valgrind's callgrind
    (the same count on a loaded machine): VQF.updateBatch over the whole trial less over its first
    1000 samples (the call's fixed cost), mocap's AttitudeEstimator::Update through mocap-filter."""
    if not shutil.which("valgrind"):
        sys.exit("compare_vqf: --instructions needs valgrind (apt install valgrind)")

    def count(cmd, toggle):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "cg.out")
            r = subprocess.run(["valgrind", "--tool=callgrind", "--toggle-collect=" + toggle, "--callgrind-out-file=" + out, *cmd],
                               capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit("compare_vqf: callgrind failed: " + r.stderr[-500:])
            for line in open(out):
                if line.startswith("totals:") or line.startswith("summary:"):
                    return int(line.split()[1])
        sys.exit("compare_vqf: no totals in callgrind's output")

    path = os.path.join(data, SPEED_TRIAL + ".csv.gz")
    prog = ("import sys; sys.path.insert(0, %r); import compare_vqf as c, numpy as np; from vqf import VQF; "
            "t, g, a, m = c.load(%r); n = int(sys.argv[1]); "
            "VQF(float(np.median(np.diff(t)))).updateBatch(*(np.ascontiguousarray(x[:n]) for x in (g, a, m)))"
            % (os.path.dirname(os.path.abspath(__file__)), path))
    print("counting instructions (callgrind, about a minute)", file=sys.stderr, flush=True)
    v_all = count([sys.executable, "-c", prog, str(n_samples)], "*updateBatch*")
    v_few = count([sys.executable, "-c", prog, "1000"], "*updateBatch*")
    vqf_ipu = (v_all - v_few) / (n_samples - 1000)
    m_all = count([os.path.join(bin_dir, "mocap-filter"), "-q", "-i", path, "-o", os.devnull],
                  "mocap::fusion::AttitudeEstimator::Update(*")
    mocap_ipu = m_all / n_samples
    print("instructions per 9D update on trial 06: mocap %.0f, VQF %.0f: %.2fx" % (mocap_ipu, vqf_ipu, mocap_ipu / vqf_ipu))
    return {"mocap": mocap_ipu, "vqf": vqf_ipu, "ratio": mocap_ipu / vqf_ipu}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="../shared/data/broad")
    ap.add_argument("--out", default="vqf_out")
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--reps", type=int, default=5, help="timing repetitions of each side per round (default 5)")
    ap.add_argument("--speed-rounds", type=int, default=5,
                    help="rounds of timing, VQF then mocap in each; the ratio reported is the median of the rounds' (default 5)")
    ap.add_argument("--instructions", action="store_true",
                    help="also count instructions per update of both (valgrind's callgrind: a figure the machine's load does not move)")
    ap.add_argument("--stress", action="store_true",
                    help="the stress suite instead of BROAD: mocap-bench-stress writes its trials into OUT/suite, VQF runs on them, "
                         "mocap-bench-stress scores both (table per condition, OUT/stress.json, OUT/stress.png)")
    ap.add_argument("--trials", type=int, default=4, help="--stress: trials per condition (default 4)")
    ap.add_argument("--scale", type=float, default=1.0, help="--stress: length of each trial's motion, relative (default 1)")
    ap.add_argument("--param", "-p", action="append", default=[], help="--stress: a mocap filter parameter NAME=VALUE (repeatable)")
    ap.add_argument("conditions", nargs="*", help="--stress: only these condition classes (default: all)")
    a = ap.parse_args()
    try:
        import vqf  # noqa: F401
    except ImportError:
        sys.exit("compare_vqf: the vqf package is missing: pip install vqf")
    if a.conditions and not a.stress:
        sys.exit("compare_vqf: condition classes are for --stress")
    os.makedirs(a.out, exist_ok=True)
    if a.stress:
        return stress(a)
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
    # Speed, interleaved: VQF, mocap, VQF, mocap ... Each round's two figures are measured
    # seconds apart, under the same load: the ratio per round, and its median over the rounds.
    t, gyr, acc, mag = load(os.path.join(a.data, SPEED_TRIAL + ".csv.gz"))
    rounds = []
    for r in range(a.speed_rounds):
        print("\r[%d/%d] timing VQF and mocap on trial 06" % (r + 1, a.speed_rounds), end="", file=sys.stderr, flush=True)
        rounds.append((vqf_ns_per_sample(t, gyr, acc, mag, a.reps), mocap_ns_per_sample(a.bin, a.data)))
    print(file=sys.stderr)
    speed = {}
    for d in ("9D", "6D"):
        ratios = sorted(mo[d] / vq[d] for vq, mo in rounds)
        vv = min(vq[d] for vq, _ in rounds)
        mm = min(mo[d] for _, mo in rounds)
        med = ratios[len(ratios) // 2]
        speed[d] = {"vqf_ns": vv, "mocap_ns": mm, "ratio": med, "ratio_min": ratios[0], "ratio_max": ratios[-1],
                    "rounds": len(rounds)}
        print("speed %s on trial 06 (%d samples): mocap %.0f ns, VQF %.0f ns per sample (fastest of %d rounds); "
              "per-round ratio median %.2fx VQF's cost (%.2f-%.2f)" % (d, len(t), mm, vv, len(rounds), med, ratios[0], ratios[-1]))
    if a.instructions:
        speed["instructions"] = instructions(a.bin, a.data, len(t))
    gm, gv = m["groups"][0], v["groups"][0]
    print("mean over %d trials: 9D total mocap %.3f / VQF %.3f deg; 9D inclination %.3f / %.3f; 6D inclination %.3f / %.3f"
          % (gm["trials"], gm["total_9d"], gv["total_9d"], gm["inclination_9d"], gv["inclination_9d"], gm["inclination_6d"], gv["inclination_6d"]))
    json.dump({"trials": rows, "groups": {"mocap": m["groups"], "vqf": v["groups"]}, "speed": speed},
              open(os.path.join(a.out, "comparison.json"), "w"), indent=2)


def stress(a):
    suite, vout = os.path.join(a.out, "suite"), os.path.join(a.out, "vqf")
    os.makedirs(suite, exist_ok=True)
    os.makedirs(vout, exist_ok=True)
    bench = os.path.join(a.bin, "mocap-bench-stress")
    common = ["--trials", str(a.trials), "--scale", str(a.scale)]
    subprocess.run([bench, *common, "--write", suite, *a.conditions], check=True, stdout=subprocess.DEVNULL)
    names = trials(suite)
    for i, n in enumerate(names):
        print("\r[%2d/%d] VQF on %s   " % (i + 1, len(names), n), end="", file=sys.stderr, flush=True)
        t, gyr, acc, mag = load(os.path.join(suite, n + ".csv.gz"))
        q9, q6 = run_vqf(t, gyr, acc, mag)
        write(os.path.join(vout, n + ".9d.csv"), t, q9)
        write(os.path.join(vout, n + ".6d.csv"), t, q6)
    print(file=sys.stderr)
    params = [x for p in a.param for x in ("-p", p)]
    js = os.path.join(a.out, "stress.json")
    subprocess.run([bench, *common, *params, "--from", vout, "--label", "VQF", "--json", js, *a.conditions], check=True)
    d = json.load(open(js))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    cs = d["conditions"]
    x = np.arange(len(cs))
    fig, ax = plt.subplots(1, 2, figsize=(13, 4.5))
    w = 0.2
    for k, (key, lab) in enumerate((("total_9d", "mocap 9D"), ("other_total_9d", "VQF 9D"),
                                    ("heading_aligned_9d", "mocap 9D heading (offset removed)"),
                                    ("heading_aligned_6d", "mocap 6D heading (offset removed)"))):
        ax[0].bar(x + (k - 1.5) * w, [c[key] for c in cs], w, label=lab)
    ax[0].set_ylabel("RMSE, deg (log)")
    ax[0].set_yscale("log")
    ax[0].set_title("stress suite: mocap against VQF (mean of %d trials per condition)" % d["trials_per_condition"])
    for k, (key, lab) in enumerate((("inclination_9d", "mocap 9D"), ("other_inclination_9d", "VQF 9D"),
                                    ("inclination_6d", "mocap 6D"), ("other_inclination_6d", "VQF 6D"))):
        ax[1].bar(x + (k - 1.5) * w, [c[key] for c in cs], w, label=lab)
    ax[1].set_ylabel("inclination RMSE, deg")
    ax[1].set_title("inclination")
    for a_ in ax:
        a_.set_xticks(x)
        a_.set_xticklabels([c["condition"] for c in cs], rotation=40, ha="right")
        a_.legend(fontsize=8)
        a_.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "stress.png"), dpi=90)
    print("wrote", os.path.join(a.out, "stress.png"), file=sys.stderr)


if __name__ == "__main__":
    main()
