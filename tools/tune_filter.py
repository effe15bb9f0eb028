#!/usr/bin/env python3
"""Coordinate-descent search of ONE global mocap filter parameter set over all BROAD trials.

Objective (lower is better): mean 9D total + W * (mean 9D inclination + mean 6D inclination)
+ 0.5 * mean total of the magnet trials (28-36), all in degrees, from mocap-filter-eval --json.
Usage: tools/tune_filter.py [--eval build/bin/mocap-filter-eval] [--data DIR] [--rounds N] [NAME=VALUE ...]
"""
import argparse, json, subprocess, sys, tempfile, os
W_INC = 1.0

PARAMS = ["scale_sigma_init", "scale_forgetting_time", "tau_acc", "acc_adapt_gyr", "acc_adapt_acc", "acc_adapt_tau", "tau_mag", "bias_sigma_motion",
          "bias_sigma_rest", "bias_forgetting_time", "rest_th_gyr", "rest_th_acc", "rest_min_time",
          "rest_filter_tau", "mag_norm_th", "mag_dip_th", "mag_min_undisturbed_time", "mag_ref_tau",
          "mag_current_tau"]

def run(ev, data, params):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        path = f.name
    cmd = [ev, "--png", "", "--json", path, "--data", data]
    for k, v in params.items():
        cmd += ["-p", f"{k}={v:g}"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        return None, r.stderr.strip()
    js = json.load(open(path)); os.unlink(path)
    g = {x["name"]: x for x in js["groups"]}
    a, m = g["mean, all trials"], g["mean, magnet (28-36)"]
    J = a["total_9d"] + W_INC * (a["inclination_9d"] + a["inclination_6d"]) + 0.5 * m["total_9d"]
    return J, a | {"magnet_total": m["total_9d"]}

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--eval", default="build/bin/mocap-filter-eval")
    ap.add_argument("--data", default="../shared/data/broad")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--inclination-weight", type=float, default=1.0)
    ap.add_argument("start", nargs="*")
    a = ap.parse_args()
    global W_INC
    W_INC = a.inclination_weight
    p = {}
    for kv in a.start:
        k, v = kv.split("="); p[k] = float(v)
    best, info = run(a.eval, a.data, p)
    print(f"start J={best:.4f} {info}", flush=True)
    step = 1.5
    for rnd in range(a.rounds):
        improved = False
        for name in PARAMS:
            cur = p.get(name)
            if cur is None:
                out = subprocess.run([a.eval, "--help"], capture_output=True, text=True).stdout
                line = [l for l in out.splitlines() if l.startswith(name + " ")][0]
                cur = float(line.split("=")[1].split("#")[0]); p[name] = cur
            for f in (step, 1 / step):
                trial = dict(p); trial[name] = cur * f
                J, inf = run(a.eval, a.data, trial)
                if J is not None and J < best - 1e-4:
                    best, info, p = J, inf, trial
                    improved = True
                    print(f"round {rnd} {name}={trial[name]:g} J={J:.4f} tot={inf['total_9d']:.3f} "
                          f"inc={inf['inclination_9d']:.3f} inc6={inf['inclination_6d']:.3f} "
                          f"mag={inf['magnet_total']:.3f}", flush=True)
                    break
        if not improved:
            step = step ** 0.5
            print(f"round {rnd}: no gain, step -> {step:.3f}", flush=True)
    print("best", " ".join(f"{k}={v:g}" for k, v in p.items()), f"J={best:.4f}", info)

if __name__ == "__main__":
    main()
