#!/usr/bin/python3
"""Plots of a diagnose report folder: curves.png (lab replicates and their band, the baseline
and the best-effect curves, per normal stress) and gaps.png (feature gaps before and after, in
units of lab scatter). Reads plot_manifest.csv and gaps.csv written by diagnose."""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_curve(path):
    cols = {}
    with open(path) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    head = [h.strip() for h in rows[0]]
    for i, h in enumerate(head):
        try:
            cols[h] = np.array([float(r[i]) for r in rows[1:]])
        except (ValueError, IndexError):
            pass
    x = cols["shear_displacement_mm"]
    return x, cols["shear_stress_kPa"], cols.get("vertical_displacement_mm")


def main(folder):
    with open(os.path.join(folder, "plot_manifest.csv")) as f:
        items = list(csv.DictReader(f))
    stresses = sorted({float(i["normal_stress_kPa"]) for i in items})
    fig, axes = plt.subplots(2, len(stresses), figsize=(5.5 * len(stresses), 7), squeeze=False)
    for k, s in enumerate(stresses):
        ax_t, ax_v = axes[0][k], axes[1][k]
        labs = [read_curve(i["path"]) for i in items if i["kind"] == "lab" and float(i["normal_stress_kPa"]) == s]
        if labs:
            x = labs[0][0]
            x = x[(x >= max(c[0][0] for c in labs)) & (x <= min(c[0][-1] for c in labs))]
            for q, ax in ((1, ax_t), (2, ax_v)):
                if any(c[q] is None for c in labs):
                    continue
                ys = np.array([np.interp(x, c[0], c[q]) for c in labs])
                m = ys.mean(axis=0)
                sd = ys.std(axis=0, ddof=1) if len(labs) > 1 else np.zeros_like(m)
                ax.fill_between(x, m - 2 * sd, m + 2 * sd, color="0.85", label="lab mean +- 2 sd")
                for y in ys:
                    ax.plot(x, y, color="0.55", lw=0.6)
        for i in items:
            if float(i["normal_stress_kPa"]) != s or i["kind"] == "lab":
                continue
            x, t, v = read_curve(i["path"])
            style = dict(color="tab:blue", label="baseline") if i["kind"] == "baseline" else dict(
                color="tab:red", label=i["kind"].replace("best:", "with "))
            ax_t.plot(x, t, lw=1.2, **style)
            if v is not None:
                ax_v.plot(x, v, lw=1.2, **style)
        ax_t.set_title(f"{s:g} kPa")
        ax_t.set_ylabel("shear stress (kPa)")
        ax_v.set_ylabel("vertical displacement (mm)")
        ax_v.set_xlabel("shear displacement (mm)")
        ax_t.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "curves.png"), dpi=110)

    with open(os.path.join(folder, "gaps.csv")) as f:
        rows = list(csv.DictReader(f))
    names = [r["target"] for r in rows]
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7.5, 0.35 * len(names) + 1.5))
    series = [("z_before", "baseline", "tab:blue"), ("z_after_predicted", "best effect, predicted", "tab:orange"),
              ("z_after_realised", "best effect, re-run", "tab:red")]
    h = 0.27
    for j, (col, label, colour) in enumerate(series):
        vals = np.array([float(r[col]) if r[col] not in ("", "nan") else np.nan for r in rows])
        if np.all(np.isnan(vals)):
            continue
        ax.barh(y + (j - 1) * h, np.nan_to_num(vals), height=h, color=colour, label=label)
    ax.axvline(-2, color="0.5", ls=":")
    ax.axvline(2, color="0.5", ls=":")
    ax.set_yticks(y)
    ax.set_yticklabels(names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("gap: (simulation - lab mean) / lab sd")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "gaps.png"), dpi=110)


if __name__ == "__main__":
    main(sys.argv[1])
