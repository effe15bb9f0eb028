#!/usr/bin/env python3
"""How far the magnetic field a sensor sees moves from the field it saw at the start.

For every trial in BROAD's format in DIR (<name>.csv.gz: t,gx,gy,gz,ax,ay,az,mx,my,mz and
<name>.truth.csv.gz: t,qw,qx,qy,qz,movement, body to ENU; the 14 shared BROAD trials, or a
stress suite written by `mocap-bench-stress --write DIR`) the magnetometer is turned into the
earth frame with the reference orientation, and its horizontal direction is compared with its
mean over the rest before the first movement. A field that is uniform over the workspace and a
magnetometer that is calibrated keep that direction whatever the sensor does; what moves is what
a 9D filter's heading follows if it trusts the field. The field is averaged over windows of
--window s first (a heading filter averages it over tens of seconds: the samples' own noise and
the reference's small tilt errors, large in the horizontal direction under a steep dip, are not
what it follows). Per trial, over the windows within the movement:

  off start  RMS of the horizontal direction's angle from the start's, deg
  spread     its standard deviation (the part that is not one constant offset), deg
  p95        95th percentile of the angle's magnitude, deg
  |B|        RMS relative change of the field's magnitude from the start's, %
  dip        RMS change of the dip angle from the start's, deg

Usage: field_deviation.py DIR [PREFIX ...] [--window S] [--json FILE] [--png FILE]
  PREFIX ...  only the trials whose names start with one of these
  --window S  averaging window, s (default 1; 0: every sample)
  --json FILE every figure as JSON
  --png FILE  the angle against time per trial (needs matplotlib)
"""
import argparse
import gzip
import json
import math
import os
import sys

import numpy as np


def load(path):
    with gzip.open(path, "rt") as f:
        next(f)
        return np.loadtxt(f, delimiter=",", ndmin=2)


def rotate(q, v):
    """v (n x 3) turned by the unit quaternions q (n x 4, w first): q v q*."""
    w, u = q[:, :1], q[:, 1:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def wrap(a):
    return (a + 180.0) % 360.0 - 180.0


def trial_figures(data_dir, name, window_s):
    imu = load(os.path.join(data_dir, name + ".csv.gz"))
    truth = load(os.path.join(data_dir, name + ".truth.csv.gz"))
    if imu.shape[0] != truth.shape[0] or imu.shape[1] < 10 or truth.shape[1] < 6:
        raise ValueError(f"{name}: the IMU and truth files do not match BROAD's format")
    q = truth[:, 1:5]
    valid = np.all(np.isfinite(q), axis=1)
    qn = np.where(valid[:, None], q, [1.0, 0, 0, 0])
    qn = qn / np.linalg.norm(qn, axis=1, keepdims=True)
    m = rotate(qn, imu[:, 7:10])  # ENU: x east, y north, z up
    moving = (truth[:, 5] != 0) & valid
    if not moving.any():
        raise ValueError(f"{name}: no movement samples with a reference")
    first_move = int(np.argmax(truth[:, 5] != 0))
    start = valid.copy()
    start[first_move:] = False
    if start.sum() < 10:  # no rest with a reference before the movement: its first second
        idx = np.flatnonzero(moving)[: max(10, int(1.0 / np.median(np.diff(imu[:, 0]))))]
        start = np.zeros_like(valid)
        start[idx] = True
    m0 = m[start].mean(axis=0)
    az0 = math.degrees(math.atan2(m0[0], m0[1]))
    dip0 = math.degrees(math.atan2(-m0[2], math.hypot(m0[0], m0[1])))
    n0 = np.linalg.norm(m0)
    t = imu[:, 0]
    if window_s > 0:
        # window means of the field over movement samples (a window needs half of its samples)
        fs = 1.0 / np.median(np.diff(t))
        w = max(1, int(round(window_s * fs)))
        k = np.arange(len(t)) // w
        idx = np.flatnonzero(moving)
        cnt = np.bincount(k[idx], minlength=k[-1] + 1)
        sums = np.stack([np.bincount(k[idx], weights=m[idx, j], minlength=k[-1] + 1) for j in range(3)], axis=1)
        tsum = np.bincount(k[idx], weights=t[idx], minlength=k[-1] + 1)
        keep = cnt >= max(1, w // 2)
        mm = sums[keep] / cnt[keep, None]
        tm = tsum[keep] / cnt[keep]
        if len(mm) == 0:
            raise ValueError(f"{name}: no {window_s} s window within the movement")
    else:
        mm, tm = m[moving], t[moving]
    az = wrap(np.degrees(np.arctan2(mm[:, 0], mm[:, 1])) - az0)
    dip = np.degrees(np.arctan2(-mm[:, 2], np.hypot(mm[:, 0], mm[:, 1]))) - dip0
    rel = np.linalg.norm(mm, axis=1) / n0 - 1.0
    return {
        "name": name,
        "off_start_deg": float(np.sqrt(np.mean(az**2))),
        "spread_deg": float(np.std(az)),
        "p95_deg": float(np.percentile(np.abs(az), 95)),
        "magnitude_change_pct": float(100 * np.sqrt(np.mean(rel**2))),
        "dip_change_deg": float(np.sqrt(np.mean(dip**2))),
        "samples": int(moving.sum()),
        "windows": int(len(mm)),
    }, (tm, az)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir")
    ap.add_argument("prefix", nargs="*")
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--json")
    ap.add_argument("--png")
    a = ap.parse_intermixed_args()
    if not os.path.isdir(a.dir):
        sys.exit(f"field_deviation: {a.dir}: not a directory")
    names = sorted(n[: -len(".csv.gz")] for n in os.listdir(a.dir)
                   if n.endswith(".csv.gz") and not n.endswith(".truth.csv.gz"))
    if a.prefix:
        names = [n for n in names if any(n.startswith(p) for p in a.prefix)]
    if not names:
        sys.exit(f"field_deviation: no trials in {a.dir}" + (" with those prefixes" if a.prefix else ""))
    rows, traces = [], []
    print(f"{'trial':44s} {'off start':>9s} {'spread':>7s} {'p95':>6s} {'|B| %':>6s} {'dip':>6s}")
    for i, n in enumerate(names):
        try:
            f, tr = trial_figures(a.dir, n, a.window)
        except (OSError, ValueError, StopIteration) as e:
            sys.exit(f"field_deviation: {e}")
        rows.append(f)
        traces.append(tr)
        print(f"{n[:44]:44s} {f['off_start_deg']:9.2f} {f['spread_deg']:7.2f} {f['p95_deg']:6.2f} "
              f"{f['magnitude_change_pct']:6.2f} {f['dip_change_deg']:6.2f}", flush=True)
        print(f"  [{i + 1}/{len(names)}]", end="\r", file=sys.stderr, flush=True)
    print(" " * 20, end="\r", file=sys.stderr)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"dir": a.dir, "trials": rows}, f, indent=1)
    if a.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        cols = min(4, len(rows))
        lines = (len(rows) + cols - 1) // cols
        fig, axes = plt.subplots(lines, cols, figsize=(4 * cols, 2.4 * lines), squeeze=False)
        for ax, f, (t, az) in zip(axes.flat, rows, traces):
            ax.plot(t, az, ".-" if len(t) < 400 else "-", lw=0.5, ms=1.5)
            ax.axhline(0, color="k", lw=0.5)
            ax.set_title(f"{f['name'][:34]}\noff {f['off_start_deg']:.2f}, spread {f['spread_deg']:.2f} deg", fontsize=7)
            ax.tick_params(labelsize=6)
        for ax in list(axes.flat)[len(rows):]:
            ax.axis("off")
        fig.supxlabel("t, s (movement samples)", fontsize=8)
        fig.supylabel(f"horizontal field direction from the start's, deg ({a.window:g} s means)", fontsize=8)
        fig.tight_layout()
        fig.savefig(a.png, dpi=110)
        print("wrote", a.png)


if __name__ == "__main__":
    main()
