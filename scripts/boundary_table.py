#!/usr/bin/env python3
"""Summary of the boundary study (scripts/boundary_study.sh): cap tilt and plate compliance.

Reads the study's record (one CSV row per finished run) and writes a Markdown report: per
case (MATERIAL-CAP) the peak shear stress, the void ratio at the start of shearing, the
dilation at the end and the largest cap tilt, each as mean +- sample sd over the seeds; and
the case's effect on the peak against the baseline rigid-fixed, paired by seed (every case of
a seed shears the baseline's specimen): the mean difference, its sd over the seeds, its
standard error and z = mean / se. With --compare OTHER (the record of the other size), the
effects at both sizes side by side and the difference of the two effects with its z (the
size dependence of the effect).

    boundary_table.py RECORD.csv --size quick|full --out report.md [--plot png] [--compare OTHER.csv]
    boundary_table.py --summarise shear.csv   # one run's peak,e0,final vertical,dilation,max tilt
"""
import argparse
import csv
import math
import os
import sys

import plate_table
import plot_common

PROG = "boundary_table.py"
COLUMNS = ["case", "size", "seed", "peak_kPa", "e0", "final_vertical_mm", "dilation_mm", "max_tilt_rad",
           "wall_s", "commit"]
BASELINE = "rigid-fixed"


def fail(msg):
    print(f"{PROG}: {msg}", file=sys.stderr)
    sys.exit(2)


def summarise(path):
    """peak, e0, final vertical, dilation (plate_table's) and the largest cap tilt (rad)."""
    peak, e0, final, dilation = plate_table.read_run(path)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    tilt = 0.0
    if rows and "cap_tilt_x_rad" in rows[0]:
        try:
            tilt = max(math.hypot(float(r["cap_tilt_x_rad"]), float(r["cap_tilt_y_rad"])) for r in rows)
        except ValueError as err:
            fail(f"{path}: {err}")
    return peak, e0, final, dilation, tilt


def read_record(path, size):
    """{case: {seed: (peak, e0, final, dilation, tilt)}} of the record's runs of SIZE."""
    runs = {}
    for k, r in enumerate(plate_table.record_rows(path, COLUMNS, "boundary-study", fail), start=1):
        if r["size"] != size:
            continue
        try:
            runs.setdefault(r["case"], {})[int(r["seed"])] = tuple(
                float(r[c]) for c in ("peak_kPa", "e0", "final_vertical_mm", "dilation_mm", "max_tilt_rad"))
        except (TypeError, ValueError) as err:
            fail(f"{path}: row {k}: {err}")
    return runs


def effect(runs, case):
    """Paired differences of the peak from the baseline over the seeds both have:
    (mean, sd, n, se) or None."""
    base = runs.get(BASELINE, {})
    d = [runs[case][s][0] - base[s][0] for s in sorted(set(runs.get(case, {})) & set(base))]
    if not d:
        return None
    m, sd, n = plate_table.mean_sd(d)
    se = sd / math.sqrt(n) if n > 1 else float("nan")
    return m, sd, n, se


def fmt_effect(e, base_peak):
    if e is None:
        return "-", "-"
    m, sd, n, se = e
    if n < 2:  # one seed: no scatter to give
        return f"{m:+.2f} ({100.0 * m / base_peak:+.1f} %, n 1, no scatter)", "-"
    z = f"{m / se:+.2f}" if se > 0 else "-"
    return f"{m:+.2f} +- {sd:.2f} ({100.0 * m / base_peak:+.1f} %, n {n})", z


def pm(mean, sd, n, fmt, sd_fmt=None):
    """'mean +- sd', or the mean alone with "(n 1)" for one seed."""
    return f"{mean:{fmt}} +- {sd:{sd_fmt or fmt}}" if n > 1 else f"{mean:{fmt}} (n 1)"


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    ap.add_argument("record", nargs="?")
    ap.add_argument("--summarise", metavar="SHEAR_CSV")
    ap.add_argument("--size", choices=["quick", "full"])
    ap.add_argument("--out")
    ap.add_argument("--plot")
    ap.add_argument("--compare", metavar="OTHER_RECORD")
    args = ap.parse_args()
    if args.summarise:
        if not os.path.isfile(args.summarise):
            fail(f"{args.summarise}: no such file")
        print(",".join(f"{v:.6g}" for v in summarise(args.summarise)))
        return 0
    if not (args.record and args.size and args.out):
        fail("RECORD, --size and --out are needed (or --summarise SHEAR_CSV)")
    runs = read_record(args.record, args.size)
    if BASELINE not in runs:
        fail(f"{args.record}: no finished {BASELINE} run of size {args.size}")
    other_size = "full" if args.size == "quick" else "quick"
    other = read_record(args.compare, other_size) if args.compare else {}
    cases = [BASELINE] + sorted(c for c in runs if c != BASELINE)
    base_peak = plate_table.mean_sd([v[0] for v in runs[BASELINE].values()])[0]
    out = [f"# Boundary study ({args.size} size): cap tilt and plate compliance", "",
           f"Runs recorded in `{args.record}`. Peak: the largest shear stress after a {plate_table.SMOOTHING_MM} mm "
           "moving average; +- is the sample sd over the seeds. Effect: the peak's paired difference from "
           f"{BASELINE} over the seeds (each case shears that seed's baseline specimen), with z = mean / "
           "standard error.", "",
           "| case | n | e0 | peak (kPa) | effect on the peak (kPa) | z | dilation (mm) | largest cap tilt (rad) |",
           "|---|---|---|---|---|---|---|---|"]
    for c in cases:
        vals = list(runs[c].values())
        pk, pk_sd, n = plate_table.mean_sd([v[0] for v in vals])
        e0, e0_sd, _ = plate_table.mean_sd([v[1] for v in vals])
        dil, dil_sd, _ = plate_table.mean_sd([v[3] for v in vals])
        tl, tl_sd, _ = plate_table.mean_sd([v[4] for v in vals])
        eff, z = fmt_effect(effect(runs, c), base_peak) if c != BASELINE else ("-", "-")
        out.append(f"| {c} | {n} | {pm(e0, e0_sd, n, '.3f')} | {pm(pk, pk_sd, n, '.2f')} | {eff} | {z} | "
                   f"{pm(dil, dil_sd, n, '.3f')} | {pm(tl, tl_sd, n, '.2e', '.1e')} |")
    if other:
        out += ["", f"| case | effect, {args.size} (kPa) | effect, {other_size} (kPa) | difference (kPa) | z of the difference |",
                "|---|---|---|---|---|"]
        other_peak = plate_table.mean_sd([v[0] for v in other[BASELINE].values()])[0] if BASELINE in other else float("nan")
        for c in cases[1:]:
            a, b = effect(runs, c), effect(other, c)
            if a is None or b is None:
                continue
            # z only where both sizes have a scatter (2 or more seeds each).
            se = math.sqrt(a[3] ** 2 + b[3] ** 2) if a[2] > 1 and b[2] > 1 else 0.0
            z = f"{(a[0] - b[0]) / se:+.2f}" if se > 0 else "-"
            out.append(f"| {c} | {fmt_effect(a, base_peak)[0]} | {fmt_effect(b, other_peak)[0]} | {a[0] - b[0]:+.2f} | {z} |")
    with open(args.out, "w") as f:
        f.write("\n".join(out) + "\n")
    print(f"wrote {args.out}")
    if args.plot:
        plt = plot_common.pyplot(PROG)
        if plt is None:
            return 1
        # Left: each case's effect on the peak at each size; right: the cap's largest tilt of
        # the cases whose cap may tilt (log scale), both with their sd over the seeds.
        fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(9.6, 3.8), gridspec_kw={"width_ratios": [3, 2]})
        shown = cases[1:]
        tilting = [c for c in shown if not c.endswith("-fixed")]
        for rec, size, dx, colour in ((runs, args.size, 0.0, "C0"), (other, other_size, 0.15, "C1")):
            if not rec or BASELINE not in rec:
                continue
            ref = plate_table.mean_sd([v[0] for v in rec[BASELINE].values()])[0]
            for k, c in enumerate(shown):
                e = effect(rec, c)
                if e is None:
                    continue
                ax.errorbar(k + dx, 100.0 * e[0] / ref, yerr=100.0 * e[1] / ref if e[2] > 1 else None, fmt="o",
                            color=colour, capsize=3, label=f"{size} size (mean +- sd over seeds)" if k == 0 else None)
            for k, c in enumerate(tilting):
                if c not in rec:
                    continue
                tl, tl_sd, n = plate_table.mean_sd([v[4] for v in rec[c].values()])
                ax_t.errorbar(k + dx, tl, yerr=tl_sd if n > 1 else None, fmt="s", color=colour, capsize=3,
                              label=f"{size} size (n {n})" if k == 0 else None)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_xticks(range(len(shown)), shown, rotation=20)
        ax.set_ylabel(f"peak against {BASELINE} (%)")
        ax.legend(fontsize=8)
        if tilting:
            ax_t.set_yscale("log")
            ax_t.set_xticks(range(len(tilting)), tilting, rotation=20)
            ax_t.set_xlim(-0.5, len(tilting) - 0.35)
            ax_t.set_ylabel("largest cap tilt (rad)")
            ax_t.legend(fontsize=8)
        else:
            ax_t.set_axis_off()
        fig.tight_layout()
        return plot_common.save(fig, args.plot, PROG, 120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
