#!/usr/bin/env python3
"""tools/tune_filter.py's cross-validation on a small subset (ctest Tools.TuneFilterCrossValidates).

BROAD trial 36 (tests/data/broad) is cut into three trials of its own (one third each, the
truth with it), the descent is run for two parameters and one round, leave-one-trial-out, and the
result is checked for what the tool promises: three folds, each trial held out exactly once,
the cross-validated figures the mean of the held-out ones, every held-out figure equal to what
mocap-filter-eval gives for that trial with the fold's parameters, and a choice made on the
cross-validated J.

Usage: tune_filter_cv.py BIN_DIR TEST_DATA_DIR WORK_DIR REPO_DIR
"""
import gzip, json, os, shutil, subprocess, sys


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def main():
    bin_dir, data_dir, work, repo = sys.argv[1:5]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    src = os.path.join(data_dir, "broad", "36_disturbed_attached_magnet_5cm")
    imu = gzip.open(src + ".csv.gz", "rt").read().splitlines()
    truth = gzip.open(src + ".truth.csv.gz", "rt").read().splitlines()
    if len(imu) != len(truth) or len(imu) < 3000:
        fail("the test trial's rows do not match")
    n = len(imu) - 1
    names = []
    for k in range(3):
        rows = range(1 + k * n // 3, 1 + (k + 1) * n // 3)
        name = f"9{k}_part{k}"
        names.append(name)
        # Each part's time starts at 0 (the filter starts there).
        t0 = float(imu[rows[0]].split(",")[0])
        def shift(line):
            f = line.split(",")
            f[0] = repr(round(float(f[0]) - t0, 6))
            return ",".join(f)
        with gzip.open(os.path.join(work, name + ".csv.gz"), "wt") as f:
            f.write(imu[0] + "\n" + "\n".join(shift(imu[i]) for i in rows) + "\n")
        with gzip.open(os.path.join(work, name + ".truth.csv.gz"), "wt") as f:
            f.write(truth[0] + "\n" + "\n".join(shift(truth[i]) for i in rows) + "\n")
    ev = os.path.join(bin_dir, "mocap-filter-eval")
    out = os.path.join(work, "cv.json")
    r = subprocess.run([sys.executable, os.path.join(repo, "tools", "tune_filter.py"), "--eval", ev, "--data", work,
                        "--rounds", "1", "--params", "tau_acc,tau_mag", "--cv", "loto", "--json", out],
                       capture_output=True, text=True, timeout=600)
    print(r.stdout)
    if r.returncode != 0:
        fail("tune_filter.py failed: " + r.stderr[-2000:])
    res = json.load(open(out))
    if sorted(res["trials"]) != names:
        fail(f"trials {res['trials']}")
    folds = res["folds"]
    if len(folds) != 3:
        fail(f"{len(folds)} folds, want 3")
    held = sorted(t for f in folds for t in f["held_out"])
    if held != names:
        fail(f"held out {held}: each trial exactly once")
    # The cross-validated mean is the mean of the held-out figures.
    mean = sum(f["held_out_total_9d"] for f in folds) / 3
    if abs(mean - res["cross_validated"]["total_9d"]) > 1e-9:
        fail(f"cross-validated total {res['cross_validated']['total_9d']} is not the held-out mean {mean}")
    # Each held-out figure is mocap-filter-eval's for that trial with the fold's parameters.
    for f in folds:
        params = dict(res["start"]["params"], **f["params_changed"])
        cmd = [ev, "--png", "", "--json", os.path.join(work, "one.json"), "--data", work, f["held_out"][0]]
        for k, v in params.items():
            cmd += ["-p", f"{k}={v:.6g}"]
        subprocess.run(cmd, check=True, capture_output=True, timeout=300)
        one = json.load(open(os.path.join(work, "one.json")))["trials"][0]
        if abs(one["total_9d"] - f["held_out_total_9d"]) > 1e-3:
            fail(f"fold {f['held_out']}: held-out {f['held_out_total_9d']} but mocap-filter-eval says {one['total_9d']}")
    want = "tuned" if res["cross_validated"]["J"] < res["start"]["J"] - 1e-4 else "start"
    if res["choice"] != want:
        fail(f"choice {res['choice']}, the cross-validated J says {want}")
    print(f"OK: 3 folds, cross-validated total 9D {res['cross_validated']['total_9d']:.3f} deg "
          f"(in-sample {res['in_sample']['total_9d']:.3f}, start {res['start']['total_9d']:.3f}), choice {res['choice']}")


if __name__ == "__main__":
    main()
