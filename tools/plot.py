#!/usr/bin/python3
"""Plots of a `flexvo eval --run DIR` result: reads DIR/eval.json, DIR/eval_series.json and
(if present) DIR/depth_eval.json, writes PNGs to DIR/plots/. Debian's python3-matplotlib."""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")  # no display on CI machines
import matplotlib.pyplot as plt  # noqa: E402

DPI = 120
EST_COLOUR = "tab:blue"
GT_COLOUR = "black"


def load(path):
    with open(path) as f:
        return json.load(f)


def top_view_axes(xyz):
    """Two axes to plot: x-z for camera-style frames (y down: the smallest extent, or under
    10% of the largest, as on a straight drive), otherwise the plane of the two largest."""
    extents = [max(p[k] for p in xyz) - min(p[k] for p in xyz) for k in range(3)]
    if extents[1] <= min(extents[0], extents[2]) or extents[1] <= 0.1 * max(extents):
        return 0, 2
    order = sorted(range(3), key=lambda k: -extents[k])
    return tuple(sorted(order[:2]))


def finish(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print("wrote", path)


def fmt(v, spec, unit=""):
    return "-" if v is None else format(v, spec) + unit


def plot_trajectory(ev, series, out):
    gt, est = series["gt_xyz"], series["est_aligned_xyz"]
    a, b = top_view_axes(gt)
    names = "xyz"
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot([p[a] for p in gt], [p[b] for p in gt], color=GT_COLOUR, lw=2, ls="--",
            label="ground truth")
    ax.plot([p[a] for p in est], [p[b] for p in est], color=EST_COLOUR, lw=1.5,
            label="estimate (%s-aligned)" % series["alignment"])
    ax.plot(gt[0][a], gt[0][b], "o", color="tab:green", ms=8, label="start")
    ax.plot(gt[-1][a], gt[-1][b], "s", color="tab:red", ms=7, label="end (ground truth)")
    ax.set_xlabel("%s [m]" % names[a])
    ax.set_ylabel("%s [m]" % names[b])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("Trajectory, top view (%s-%s)\nATE RMSE %s, path %s, drift %s" % (
        names[a], names[b], fmt(ev.get("ate_rmse_m"), ".4f", " m"),
        fmt(ev.get("path_length_m"), ".2f", " m"), fmt(ev.get("drift_percent"), ".2f", " %")))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    finish(fig, os.path.join(out, "trajectory_top.png"))


def plot_error(ev, series, out):
    t, err = series["time_s"], series["ate_error_m"]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(t, err, color=EST_COLOUR, lw=1.2, label="translation error")
    rmse = ev.get("ate_rmse_m")
    if rmse is not None:
        ax.axhline(rmse, color="tab:orange", ls="--", lw=1, label="RMSE %.4f m" % rmse)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("error [m]")
    ax.set_title("Absolute translation error after %s alignment" % series["alignment"])
    ax.set_xlim(t[0], t[-1] if len(t) > 1 else t[0] + 1)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    finish(fig, os.path.join(out, "translation_error.png"))


def plot_rig_params(ev, series, out):
    gt = series.get("rig_params_gt")
    est = series.get("rig_params_est")
    names = list(gt["names"]) if gt else []
    if est:
        names += [n for n in est["names"] if n not in names]
    if not names:
        return
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names) + 0.6), sharex=True,
                             squeeze=False)
    rmse = ev.get("rig_param_rmse_deg", {})
    for ax, name in zip(axes[:, 0], names):
        for table, colour, label, style in ((gt, GT_COLOUR, "ground truth", "--"),
                                            (est, EST_COLOUR, "estimate", "-")):
            if table and name in table["names"]:
                k = table["names"].index(name)
                values = [row[k] for row in table["values_deg"]]
                ax.plot(table["time_s"], values, color=colour, ls=style, lw=1.4, label=label)
                if table.get("sigma_deg"):
                    # +-1 sigma of the posterior; null where a frame had none.
                    sigma = [row[k] for row in table["sigma_deg"]]
                    nan = float("nan")
                    lo = [v - s if s is not None else nan for v, s in zip(values, sigma)]
                    hi = [v + s if s is not None else nan for v, s in zip(values, sigma)]
                    ax.fill_between(table["time_s"], lo, hi, color=colour, alpha=0.2, lw=0,
                                    label=label + " +-1 sigma")
        title = name
        if name in rmse:
            title += "  (RMSE %.4f deg)" % rmse[name]
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("[deg]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Rig parameters against ground truth")
    finish(fig, os.path.join(out, "rig_params.png"))


def plot_depth_roc(depth, out):
    xs = list(range(1, 11))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(xs, [depth["recall"][str(x)] * 100 for x in xs], "o-", color=EST_COLOUR,
            label="recall (textured GT pixels)")
    ax.plot(xs, [depth["accuracy"][str(x)] * 100 for x in xs], "s--", color="tab:orange",
            label="accuracy (estimates)")
    ax.axvline(3, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("relative depth error threshold [%]")
    ax.set_ylabel("share within threshold [%]")
    ax.set_xlim(0.7, 10.3)  # room for the markers at the ends
    ax.set_ylim(0, 103)
    ax.set_xticks(xs)
    ax.set_title("Depth ROC: recall@3%% = %.1f %%, coverage %.1f %%" % (
        depth["recall"]["3"] * 100, depth.get("coverage", math.nan) * 100))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    finish(fig, os.path.join(out, "depth_roc.png"))


def main():
    args = sys.argv[1:]
    depth_only = "--depth-only" in args
    args = [a for a in args if a != "--depth-only"]
    if len(args) != 1:
        sys.exit("usage: plot.py RUN_DIR [--depth-only] (with eval.json and eval_series.json "
                 "from flexvo eval, or only depth_eval.json from flexvo eval depth)")
    run = args[0]
    out = os.path.join(run, "plots")
    os.makedirs(out, exist_ok=True)
    if not depth_only:
        ev = load(os.path.join(run, "eval.json"))
        series = load(os.path.join(run, "eval_series.json"))
        plot_trajectory(ev, series, out)
        plot_error(ev, series, out)
        plot_rig_params(ev, series, out)
    depth_path = os.path.join(run, "depth_eval.json")
    if os.path.exists(depth_path):
        plot_depth_roc(load(depth_path), out)
    elif depth_only:
        sys.exit(depth_path + ": missing (run flexvo eval depth first)")


if __name__ == "__main__":
    main()
