#!/usr/bin/env python3
"""Draws mocap-posture-bench --feet-csv output: per clip, each foot's lowest point (the lower of
heel and toe) above the ground, estimated and true, the contacts (estimated: shaded; true: a bar)
and the root's height.

    build/bin/mocap-posture-bench --feet-csv /tmp/feet.csv CLIP.bvh...
    python3 tools/plot_feet.py /tmp/feet.csv feet.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    rows = list(csv.DictReader(open(argv[1])))
    clips = []
    for r in rows:
        if r["clip"] not in clips:
            clips.append(r["clip"])
    fig, axes = plt.subplots(len(clips), 1, figsize=(11, 3.6 * len(clips)), squeeze=False)
    for ax, clip in zip(axes[:, 0], clips):
        rs = [r for r in rows if r["clip"] == clip]
        t = [float(r["t"]) for r in rs]
        for side, colour, off in (("l", "tab:blue", 0.0), ("r", "tab:red", 0.004)):
            est = [100 * min(float(r["est_%s_heel" % side]), float(r["est_%s_toe" % side])) for r in rs]
            tru = [100 * min(float(r["true_%s_heel" % side]), float(r["true_%s_toe" % side])) for r in rs]
            ax.plot(t, tru, color=colour, lw=1, ls="--", label="%s foot, true" % side)
            ax.plot(t, est, color=colour, lw=1.6, label="%s foot, estimated" % side)
            y0 = -2.5 - 1.5 * (side == "r")
            for i in range(len(rs)):
                if rs[i]["est_%s_contact" % side] == "1":
                    ax.axvspan(t[i] - 0.005, t[i] + 0.005, ymin=0, ymax=0.04 + 0.04 * (side == "r"), color=colour, alpha=0.35, lw=0)
                if rs[i]["true_%s_contact" % side] == "1":
                    ax.plot([t[i] - 0.005, t[i] + 0.005], [y0, y0], color=colour, lw=3, solid_capstyle="butt")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_title("%s: the feet's lowest point above the ground (shaded: estimated contact; bars: true)" % clip, fontsize=10)
        ax.set_xlabel("s into the clip")
        ax.set_ylabel("cm")
        ax.set_ylim(-5, 30)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right", ncol=2)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
