#!/usr/bin/env python3
"""The mocap attitude filter's global parameter search, and how well it generalises.

A coordinate descent over ONE parameter set for every trial (BROAD, or any folder in its format)
minimises (lower is better, degrees, mocap-filter-eval's per-trial figures):

    J = mean 9D total + W * (mean 9D inclination + mean 6D inclination) + 0.5 * mean 9D total of
        the magnet trials (28-36) among them

Cross-validation (--cv): the same descent is run once per fold on the other folds' trials only,
and the fold's own trials are scored with what it chose; the cross-validated figure is the mean
over every trial of its score when it was held out. Tuning earns its place only if that figure
beats the starting parameters' (the same for every fold: scored as they are). mocap's defaults
were themselves chosen with all 14 BROAD trials, so their own figure is in-sample; started from
them, the cross-validation measures whether moving away from them generalises. Folds: `loto` (leave one trial out) or `condition`
(leave one BROAD condition out: slow/fast rotation, slow/fast translation, tapping/vibration,
stationary magnet, attached magnet).

Each parameter set is evaluated once on every trial (one mocap-filter-eval run, cached), so the
folds share their evaluations.

Usage: tools/tune_filter.py [--eval build/bin/mocap-filter-eval] [--data DIR] [--rounds N]
       [--cv none|loto|condition] [--params a,b,...] [--json FILE] [TRIAL_PREFIX ...] [NAME=VALUE ...]
"""
import argparse, json, os, subprocess, sys, tempfile, time

DEFAULT_PARAMS = ["scale_sigma_init", "scale_forgetting_time", "tau_acc", "mag_consistency",
                  "tau_mag", "bias_sigma_motion", "bias_sigma_rest", "bias_forgetting_time", "rest_th_gyr", "rest_th_acc",
                  "rest_min_time", "rest_filter_tau", "mag_norm_th", "mag_dip_th", "mag_min_undisturbed_time", "mag_ref_tau",
                  "mag_current_tau"]
# BROAD's conditions by trial number (the README of ../shared/data/broad).
CONDITIONS = [("rotation, slow", range(1, 6)), ("rotation, fast", range(6, 10)), ("translation, slow", range(10, 15)),
              ("translation, fast", range(15, 24)), ("tapping, vibration", range(24, 28)), ("magnet, stationary", range(28, 32)),
              ("magnet, attached", range(32, 40))]


def condition(name):
    try:
        n = int(name.split("_")[0])
    except ValueError:
        return name.rsplit("_", 1)[0]  # a stress-suite trial (mocap-bench-stress --write): its class
    for label, r in CONDITIONS:
        if n in r:
            return label
    return name


def is_magnet(name):
    try:
        return 28 <= int(name.split("_")[0]) <= 36
    except ValueError:
        return False


class Evaluator:
    """mocap-filter-eval on every selected trial, per parameter set, cached."""

    def __init__(self, ev, data, prefixes):
        self.ev, self.data, self.prefixes = ev, data, prefixes
        self.cache, self.runs, self.seconds = {}, 0, 0.0

    def trials(self, params):
        key = tuple(sorted(params.items()))
        if key in self.cache:
            return self.cache[key]
        with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
            path = f.name
        cmd = [self.ev, "--png", "", "--json", path, "--data", self.data] + list(self.prefixes)
        for k, v in params.items():
            cmd += ["-p", f"{k}={v:.6g}"]
        t0 = time.time()
        r = subprocess.run(cmd, capture_output=True, text=True)
        self.seconds += time.time() - t0
        self.runs += 1
        if r.returncode != 0:
            os.unlink(path)
            self.cache[key] = None
            return None
        js = json.load(open(path))
        os.unlink(path)
        out = {t["name"]: t for t in js["trials"]}
        self.cache[key] = out
        return out


def objective(per_trial, names, w_inc):
    """J and the means over `names` (None when a trial failed)."""
    if per_trial is None or any(n not in per_trial for n in names):
        return None, None
    rows = [per_trial[n] for n in names]
    mean = lambda k, rs: sum(r[k] for r in rs) / len(rs) if rs else 0.0
    mags = [per_trial[n] for n in names if is_magnet(n)]
    figs = {"total_9d": mean("total_9d", rows), "inclination_9d": mean("inclination_9d", rows),
            "inclination_6d": mean("inclination_6d", rows), "heading_9d": mean("heading_9d", rows),
            "magnet_total_9d": mean("total_9d", mags) if mags else None}
    J = figs["total_9d"] + w_inc * (figs["inclination_9d"] + figs["inclination_6d"]) + 0.5 * (figs["magnet_total_9d"] or 0.0)
    return J, figs


def defaults(ev):
    out = subprocess.run([ev, "--help"], capture_output=True, text=True).stdout
    d = {}
    for line in out.splitlines():
        parts = line.split("=")
        if len(parts) >= 2 and " " not in parts[0].strip() and parts[0].strip():
            try:
                d[parts[0].strip()] = float(parts[1].split("#")[0])
            except ValueError:
                pass
    return d


def descend(evaluator, start, names, params, rounds, w_inc, tag, log):
    """Coordinate descent of `params` from `start` on the trials `names`: (params, J)."""
    p = dict(start)
    best, _ = objective(evaluator.trials(p), names, w_inc)
    if best is None:
        raise SystemExit(f"tune_filter: the starting parameters fail on {tag}")
    step = 1.5
    for rnd in range(rounds):
        improved = False
        for k, name in enumerate(params):
            cur = p[name]
            for f in (step, 1 / step):
                trial = dict(p)
                trial[name] = cur * f
                J, _ = objective(evaluator.trials(trial), names, w_inc)
                if J is not None and J < best - 1e-4:
                    best, p, improved = J, trial, True
                    log(f"  {tag} round {rnd + 1} {name}={trial[name]:.6g} J={J:.4f}")
                    break
            log(f"  {tag} round {rnd + 1}/{rounds}, {k + 1}/{len(params)} parameters, "
                f"{evaluator.runs} evaluations ({evaluator.seconds:.0f} s)", progress=True)
        if not improved:
            step = step ** 0.5
    return p, best


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--eval", default="build/bin/mocap-filter-eval")
    ap.add_argument("--data", default="../shared/data/broad")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--inclination-weight", type=float, default=1.0)
    ap.add_argument("--cv", choices=["none", "loto", "condition"], default="loto")
    ap.add_argument("--params", default=",".join(DEFAULT_PARAMS), help="the parameters searched, comma-separated")
    ap.add_argument("--json", default="", help="write the result here")
    ap.add_argument("args", nargs="*", help="trial name prefixes (default: every trial) and NAME=VALUE starting values")
    a = ap.parse_args()
    if a.rounds < 1:
        raise SystemExit("tune_filter: --rounds: at least 1")
    prefixes = [x for x in a.args if "=" not in x]
    start = defaults(a.eval)
    params = [x for x in a.params.split(",") if x]
    for x in params:
        if x not in start:
            raise SystemExit(f"tune_filter: --params: no filter parameter '{x}' (mocap-filter-eval --help lists them)")
    for kv in (x for x in a.args if "=" in x):
        k, v = kv.split("=", 1)
        if k not in start:
            raise SystemExit(f"tune_filter: no filter parameter '{k}'")
        start[k] = float(v)
    start = {k: start[k] for k in params}  # only the searched ones are passed: the rest stay the eval's defaults
    ev = Evaluator(a.eval, a.data, prefixes)
    first = ev.trials(start)
    if first is None:
        raise SystemExit("tune_filter: mocap-filter-eval failed with the starting parameters")
    names = sorted(first)
    is_tty = sys.stderr.isatty()

    def log(msg, progress=False):
        if progress:
            if is_tty:
                sys.stderr.write("\r" + msg[:150].ljust(150))
                sys.stderr.flush()
            return
        if is_tty:
            sys.stderr.write("\r" + " " * 150 + "\r")
        print(msg, flush=True)

    w = a.inclination_weight
    J0, figs0 = objective(first, names, w)
    log(f"{len(names)} trials; starting parameters: J={J0:.4f} total 9D {figs0['total_9d']:.3f} deg, "
        f"inclination 9D {figs0['inclination_9d']:.3f}, 6D {figs0['inclination_6d']:.3f}")
    result = {"trials": names, "params_searched": params, "rounds": a.rounds, "cv": a.cv,
              "start": {"params": start, "J": J0, **figs0}}
    # In-sample: tuned on every trial.
    tuned, J_all = descend(ev, start, names, params, a.rounds, w, "all trials", log)
    _, figs_all = objective(ev.trials(tuned), names, w)
    result["in_sample"] = {"params": tuned, "J": J_all, **figs_all}
    log(f"in-sample (tuned on all {len(names)}): J={J_all:.4f} total 9D {figs_all['total_9d']:.3f} deg, "
        f"inclination 9D {figs_all['inclination_9d']:.3f}, 6D {figs_all['inclination_6d']:.3f}")
    if a.cv != "none":
        if len(names) < 2:
            raise SystemExit("tune_filter: cross-validation needs at least 2 trials")
        groups = {}
        for n in names:
            groups.setdefault(n if a.cv == "loto" else condition(n), []).append(n)
        if len(groups) < 2:
            raise SystemExit("tune_filter: cross-validation needs at least 2 folds")
        held = {}  # trial -> its figures when held out
        folds = []
        for i, (label, test) in enumerate(sorted(groups.items())):
            train = [n for n in names if n not in test]
            p, J = descend(ev, start, train, params, a.rounds, w, f"fold {i + 1}/{len(groups)} ({label})", log)
            per = ev.trials(p)
            for n in test:
                held[n] = per[n]
            Jt, ft = objective(per, test, w)
            J0t, f0t = objective(first, test, w)
            changed = {k: v for k, v in p.items() if abs(v - start[k]) > 1e-12 * max(1.0, abs(start[k]))}
            folds.append({"held_out": test, "params_changed": changed, "train_J": J, "held_out_J": Jt,
                          "held_out_J_start": J0t, "held_out_total_9d": ft["total_9d"], "held_out_total_9d_start": f0t["total_9d"]})
            log(f"fold {i + 1}/{len(groups)} held out {label}: total 9D {ft['total_9d']:.3f} deg tuned, "
                f"{f0t['total_9d']:.3f} with the starting parameters; {len(changed)} parameters moved")
        Jcv, cv = objective(held, names, w)
        result["cross_validated"] = {"J": Jcv, **cv}
        result["folds"] = folds
        wins = Jcv < J0 - 1e-4
        result["choice"] = "tuned" if wins else "start"
        log(f"cross-validated ({a.cv}, {len(groups)} folds): J={Jcv:.4f} total 9D {cv['total_9d']:.3f} deg, inclination 9D "
            f"{cv['inclination_9d']:.3f}, 6D {cv['inclination_6d']:.3f}"
            + (f", magnet {cv['magnet_total_9d']:.3f}" if cv["magnet_total_9d"] is not None else ""))
        log(f"the starting parameters (the same for every fold): J={J0:.4f} total 9D {figs0['total_9d']:.3f} deg")
        log("choice: the tuned set (its cross-validated J beats the start's)" if wins else
            "choice: keep the starting parameters (tuning does not beat them held out: it fits the trials it sees)")
    log("tuned " + " ".join(f"{k}={v:.6g}" for k, v in tuned.items()))
    log(f"{ev.runs} evaluations, {ev.seconds:.0f} s in mocap-filter-eval")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
