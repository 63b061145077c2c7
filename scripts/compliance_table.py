#!/usr/bin/env python3
"""Compare direct shear runs of a boundary-compliance study: a table and plots.

    python3 scripts/compliance_table.py --out DIR NAME=RUN/shear.csv [NAME=RUN/shear.csv ...]

For each run: peak shear stress (kPa), initial stiffness (kPa/mm: least-squares slope of shear
stress against shear displacement over the first 0.1 mm), maximum contraction (mm: minus the
lowest vertical displacement), maximum dilation rate (-: the largest slope d(dz)/d(dx) of the
vertical against the shear displacement, central differences over +-2 records), the largest
cap tilt (rad) and the largest plate deflection (um) where the CSV has them. Writes
DIR/compliance_table.csv, DIR/compliance_table.md and DIR/compliance_curves.png (shear stress
and vertical displacement against shear displacement, one line per run). Needs matplotlib
(Debian: python3-matplotlib) for the plot.
"""

import argparse
import csv
import math
import os
import sys

STIFFNESS_WINDOW_MM = 0.1


def read(path):
    with open(path, newline="", encoding="utf-8-sig") as handle:
        rows = [r for r in csv.reader(handle) if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 3:
        raise SystemExit(f"{path}: fewer than two data rows")
    header = [h.strip() for h in rows[0]]
    cols = {h: [] for h in header}
    for number, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise SystemExit(f"{path}: line {number}: {len(r)} fields, header has {len(header)}")
        for h, v in zip(header, r):
            cols[h].append(float(v))
    for need in ("shear_displacement_mm", "shear_stress_kPa", "vertical_displacement_mm"):
        if need not in cols:
            raise SystemExit(f"{path}: missing column '{need}'")
    return cols


def features(c):
    x, tau, dz = c["shear_displacement_mm"], c["shear_stress_kPa"], c["vertical_displacement_mm"]
    peak = max(tau)
    pts = [(a, b) for a, b in zip(x, tau) if a <= STIFFNESS_WINDOW_MM]
    if len(pts) >= 2:
        mx = sum(a for a, _ in pts) / len(pts)
        my = sum(b for _, b in pts) / len(pts)
        sxx = sum((a - mx) ** 2 for a, _ in pts)
        stiffness = sum((a - mx) * (b - my) for a, b in pts) / sxx if sxx > 0 else math.nan
    else:
        stiffness = math.nan
    contraction = -min(0.0, min(dz))
    rate = -math.inf
    for i in range(2, len(x) - 2):
        if x[i + 2] > x[i - 2]:
            rate = max(rate, (dz[i + 2] - dz[i - 2]) / (x[i + 2] - x[i - 2]))
    tilt = None
    if "cap_tilt_x_rad" in c:
        tilt = max(math.hypot(a, b) for a, b in zip(c["cap_tilt_x_rad"], c["cap_tilt_y_rad"]))
    deflection = max(c["plate_max_displacement_um"]) if "plate_max_displacement_um" in c else 0.0
    return {"peak_kPa": peak, "initial_stiffness_kPa_per_mm": stiffness,
            "max_contraction_mm": contraction, "max_dilation_rate": rate,
            "max_tilt_rad": tilt if tilt is not None else 0.0, "max_plate_displacement_um": deflection}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="NAME=path/to/shear.csv")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    runs = []
    for spec in a.runs:
        if "=" not in spec:
            raise SystemExit(f"'{spec}': expected NAME=path/to/shear.csv")
        name, path = spec.split("=", 1)
        runs.append((name, read(path)))
    os.makedirs(a.out, exist_ok=True)
    keys = ["peak_kPa", "initial_stiffness_kPa_per_mm", "max_contraction_mm", "max_dilation_rate",
            "max_tilt_rad", "max_plate_displacement_um"]
    table = [(name, features(c)) for name, c in runs]
    with open(os.path.join(a.out, "compliance_table.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run"] + keys)
        for name, ft in table:
            w.writerow([name] + [f"{ft[k]:.6g}" for k in keys])
    base = table[0][1]
    with open(os.path.join(a.out, "compliance_table.md"), "w") as f:
        f.write("| run | peak (kPa) | vs first | initial stiffness (kPa/mm) | max contraction (mm) | "
                "max dilation rate (-) | max cap tilt (rad) | max plate displacement (um) |\n")
        f.write("|---|---|---|---|---|---|---|---|\n")
        for name, ft in table:
            rel = 100.0 * (ft["peak_kPa"] / base["peak_kPa"] - 1.0)
            f.write(f"| {name} | {ft['peak_kPa']:.2f} | {rel:+.1f} % | "
                    f"{ft['initial_stiffness_kPa_per_mm']:.0f} | {ft['max_contraction_mm']:.4f} | "
                    f"{ft['max_dilation_rate']:.3f} | {ft['max_tilt_rad']:.2e} | "
                    f"{ft['max_plate_displacement_um']:.2f} |\n")
    print(open(os.path.join(a.out, "compliance_table.md")).read())
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("compliance_table.py: matplotlib missing: no plot (Debian: python3-matplotlib)", file=sys.stderr)
        return
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 8), sharex=True)
    for name, c in runs:
        ax1.plot(c["shear_displacement_mm"], c["shear_stress_kPa"], label=name, lw=1.2)
        ax2.plot(c["shear_displacement_mm"], c["vertical_displacement_mm"], label=name, lw=1.2)
    ax1.set_ylabel("shear stress (kPa)")
    ax2.set_ylabel("vertical displacement (mm, + dilation)")
    ax2.set_xlabel("shear displacement (mm)")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "compliance_curves.png"), dpi=130)


if __name__ == "__main__":
    main()
