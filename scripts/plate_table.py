#!/usr/bin/env python3
"""Summary of the boundary-plate study (scripts/plate_study.sh).

Reads the study's record (one CSV row per finished cell, written by plate_study.sh) and writes
a Markdown report: per cell (plate, stress) the peak shear stress with its scatter over seeds
(mean, sample sd, n), the void ratio at the start of shearing, the dilation at the end, the lab
row of Table 3.6 (dense) or 3.7 (loose) and where DEM lies against it (inside, above or below
the lab range, and (DEM mean - lab mid) / combined scatter, where the combined scatter is
sqrt(sd_DEM^2 + (half the lab range)^2)); per plate phi' from a Mohr-Coulomb line through
the stresses of each seed (mean and sd over seeds); the plates ranked by peak in DEM and in
the lab, with Spearman's rank correlation and its 5-95 % range from resampling the seeds.

    plate_table.py RECORD.csv --density D|L --lab data/lab_tables.csv --out report.md [--plot png]
    plate_table.py --summarise shear.csv   # one cell's peak,e0,final vertical,dilation (the record's columns)

--compare OTHER.csv [--label NAME --compare-label NAME] adds, for the cells that both records
hold, a table of the two side by side (e.g. full size against quick size): peak, e0 and
dilation of each with their seed sd, the difference of the peaks and its z =
difference / sqrt(sd_1^2 / n_1 + sd_2^2 / n_2); the plot then shows the other record's cells
beside this one's.
"""
import argparse
import csv
import math
import os
import sys

import plot_common

PROG = "plate_table.py"
PLATES = ["N", "R1.5", "R4.8", "T1.5", "T4.8", "S", "F"]
SMOOTHING_MM = 0.1  # moving-average width before the peak, as the curve features use
RECORD_COLUMNS = ["plate", "normal_stress_kPa", "density", "seed", "peak_kPa", "e0",
                  "final_vertical_mm", "dilation_mm", "wall_s", "commit"]
BOOTSTRAP = 2000


def fail(msg):
    print(f"{PROG}: {msg}", file=sys.stderr)
    sys.exit(2)


def read_run(path):
    """(peak kPa, void ratio at the start, final vertical mm, total dilation mm) of one run."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    need = ("shear_displacement_mm", "shear_stress_kPa", "vertical_displacement_mm", "void_ratio")
    if not rows or any(k not in rows[0] for k in need):
        fail(f"{path}: not a shear.csv with the columns {', '.join(need)}")
    try:
        x = [float(r["shear_displacement_mm"]) for r in rows]
        tau = [float(r["shear_stress_kPa"]) for r in rows]
        v = [float(r["vertical_displacement_mm"]) for r in rows]
        e0 = float(rows[0]["void_ratio"])
    except ValueError as err:
        fail(f"{path}: {err}")
    return smoothed_peak(x, tau), e0, v[-1], v[-1] - min(v)


def smoothed_peak(x, tau):
    """The largest shear stress after a centred moving average of width SMOOTHING_MM (truncated at the ends)."""
    smooth = []
    for xi in x:
        w = [t for xj, t in zip(x, tau) if abs(xj - xi) <= 0.5 * SMOOTHING_MM]
        smooth.append(sum(w) / len(w))
    return max(smooth)


def record_rows(path, columns, kind, fail_with=None):
    """The rows of a study record (comment lines skipped) whose header is COLUMNS; exits 2
    naming the file otherwise (KIND: what the record is of)."""
    fail_with = fail_with or fail
    try:
        with open(path, newline="") as f:
            lines = [ln for ln in f if not ln.startswith("#")]
    except OSError as err:
        fail_with(f"{path}: {err.strerror}")
    if not lines or lines[0].strip().split(",") != columns:
        fail_with(f"{path}: not a {kind} record (columns {','.join(columns)})")
    return list(csv.DictReader(lines))


def read_record(path, density):
    """{(plate, stress): {seed: (peak, e0, final, dilation)}} of the record's cells of DENSITY."""
    rows = record_rows(path, RECORD_COLUMNS, "plate-study")
    runs = {}
    for k, r in enumerate(rows, start=1):
        if r["density"] != density:
            continue
        if r["plate"] not in PLATES:
            fail(f"{path}: row {k}: unknown plate '{r['plate']}'")
        try:
            key = (r["plate"], float(r["normal_stress_kPa"]))
            runs.setdefault(key, {})[int(r["seed"])] = tuple(
                float(r[c]) for c in ("peak_kPa", "e0", "final_vertical_mm", "dilation_mm"))
        except (TypeError, ValueError) as err:
            fail(f"{path}: row {k}: {err}")
    return runs


def mean_sd(values):
    n = len(values)
    m = sum(values) / n
    sd = math.sqrt(sum((a - m) ** 2 for a in values) / (n - 1)) if n > 1 else float("nan")
    return m, sd, n


def pm(mean, sd, n, digits):
    """'mean +- sd', or 'mean (1 seed)' where one seed gives no scatter."""
    return f"{mean:.{digits}f} +- {sd:.{digits}f}" if n > 1 else f"{mean:.{digits}f} (1 seed)"


def fit_phi(sig, tau):
    """Friction angle (deg) of the least-squares line tau = c + sigma tan(phi)."""
    n = len(sig)
    ms, mt = sum(sig) / n, sum(tau) / n
    sxx = sum((s - ms) ** 2 for s in sig)
    sxy = sum((s - ms) * (t - mt) for s, t in zip(sig, tau))
    return math.degrees(math.atan(sxy / sxx))


def ranks(values):
    order = sorted(range(len(values)), key=lambda k: values[k])
    r = [0.0] * len(values)
    k = 0
    while k < len(order):  # average ranks of ties
        j = k
        while j + 1 < len(order) and values[order[j + 1]] == values[order[k]]:
            j += 1
        for m in range(k, j + 1):
            r[order[m]] = 0.5 * (k + j) + 1
        k = j + 1
    return r


def spearman(a, b):
    ra, rb = ranks(a), ranks(b)
    ma, mb = sum(ra) / len(ra), sum(rb) / len(rb)
    num = sum((x - ma) * (y - mb) for x, y in zip(ra, rb))
    den = math.sqrt(sum((x - ma) ** 2 for x in ra) * sum((y - mb) ** 2 for y in rb))
    return num / den if den > 0 else float("nan")


def read_lab(path, density):
    table = "3.6" if density == "D" else "3.7"
    lab = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            if r["table"] == table and r["material"] == "ball_bearings":
                lab[(r["boundary"], float(r["normal_stress_kPa"]))] = r
    return lab


def compare_table(runs, other, label, other_label):
    """Markdown rows: the cells of both records side by side, with the difference of the peaks."""
    rows = ["", f"| plate | sigma_n (kPa) | n {label} / {other_label} | peak {label} (kPa) | peak {other_label} (kPa) | "
            f"difference (kPa) | z of the difference | e0 {label} / {other_label} | dilation {label} / {other_label} (mm) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for key in sorted(set(runs) & set(other), key=lambda k: (PLATES.index(k[0]), k[1])):
        a, b = list(runs[key].values()), list(other[key].values())
        pa, sa, na = mean_sd([v[0] for v in a])
        pb, sb, nb = mean_sd([v[0] for v in b])
        ea, eb = mean_sd([v[1] for v in a])[0], mean_sd([v[1] for v in b])[0]
        da, db = mean_sd([v[3] for v in a])[0], mean_sd([v[3] for v in b])[0]
        se = math.sqrt((sa ** 2 / na if na > 1 else 0.0) + (sb ** 2 / nb if nb > 1 else 0.0))
        # One seed on a side gives no scatter for it: no z rather than one that leaves it out.
        z = f"{(pa - pb) / se:+.2f}" if se > 0 and na > 1 and nb > 1 else "-"
        rows.append(f"| {key[0]} | {key[1]:g} | {na} / {nb} | {pm(pa, sa, na, 2)} | {pm(pb, sb, nb, 2)} | "
                    f"{pa - pb:+.2f} | {z} | {ea:.3f} / {eb:.3f} | {da:.3f} / {db:.3f} |")
    return rows


def main():
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    ap.add_argument("record", nargs="?")
    ap.add_argument("--summarise", metavar="SHEAR_CSV")
    ap.add_argument("--density", choices=["D", "L"])
    ap.add_argument("--lab")
    ap.add_argument("--out")
    ap.add_argument("--plot")
    ap.add_argument("--compare", metavar="OTHER_RECORD")
    ap.add_argument("--label", default="this record")
    ap.add_argument("--compare-label", default="other record")
    args = ap.parse_args()
    if args.summarise:
        if not os.path.isfile(args.summarise):
            fail(f"{args.summarise}: no such file")
        print(",".join(f"{v:.6g}" for v in read_run(args.summarise)))
        return 0
    if not (args.record and args.density and args.lab and args.out):
        fail("RECORD, --density, --lab and --out are needed (or --summarise SHEAR_CSV)")
    runs = read_record(args.record, args.density)  # (plate, stress) -> {seed: (peak, e0, final, dilation)}
    if not runs:
        fail(f"{args.record}: no finished cell of density {args.density}")
    lab = read_lab(args.lab, args.density)
    plates = [p for p in PLATES if any(k[0] == p for k in runs)]
    stresses = sorted({k[1] for k in runs})
    out = [f"# Boundary-plate study ({'dense, Table 3.6' if args.density == 'D' else 'loose, Table 3.7'})", "",
           f"Cells recorded in `{args.record}`. Peak: the largest shear stress after a {SMOOTHING_MM} mm moving average. "
           "sd: sample standard deviation over the seeds (n runs). Lab: the range of the replicates; "
           "z = (DEM mean - lab mid) / sqrt(sd_DEM^2 + (lab half-range)^2).", "",
           "| plate | sigma_n (kPa) | n | e0 | peak (kPa) | lab peak (kPa) | DEM against lab | z | final vertical (mm) | dilation (mm) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for p in plates:
        for s in stresses:
            cell = runs.get((p, s))
            if not cell:
                continue
            vals = list(cell.values())
            pk, pk_sd, n = mean_sd([v[0] for v in vals])
            e0, e0_sd, _ = mean_sd([v[1] for v in vals])
            fv, fv_sd, _ = mean_sd([v[2] for v in vals])
            dil, dil_sd, _ = mean_sd([v[3] for v in vals])
            row = lab.get((p, s))
            if row:
                lo, hi = float(row["peak_shear_stress_min_kPa"]), float(row["peak_shear_stress_max_kPa"])
                half = 0.5 * (hi - lo)
                comb = math.sqrt((pk_sd if n > 1 else 0.0) ** 2 + half ** 2)
                z = (pk - 0.5 * (lo + hi)) / comb if comb > 0 else float("nan")
                where = "inside" if lo <= pk <= hi else ("above" if pk > hi else "below")
                lab_txt, z_txt = f"{lo:.1f}-{hi:.1f}", f"{z:+.2f}"
            else:
                lab_txt, where, z_txt = "no row", "-", "-"
            out.append(f"| {p} | {s:g} | {n} | {pm(e0, e0_sd, n, 3)} | {pm(pk, pk_sd, n, 2)} | {lab_txt} | "
                       f"{where} | {z_txt} | {pm(fv, fv_sd, n, 3)} | {pm(dil, dil_sd, n, 3)} |")
    # phi' per plate from the seeds that ran every stress.
    if len(stresses) >= 2:
        out += ["", "| plate | phi' DEM (deg) | seeds | phi' lab (deg, average of Table 3.6/3.7) |", "|---|---|---|---|"]
        for p in plates:
            seeds = set.intersection(*[set(runs.get((p, s), {})) for s in stresses])
            phis = [fit_phi(stresses, [runs[(p, s)][k][0] for s in stresses]) for k in sorted(seeds)]
            labphi = [r["phi_average_deg"] for (b, _), r in lab.items() if b == p and r["phi_average_deg"]]
            if phis:
                m, sd, n = mean_sd(phis)
                out.append(f"| {p} | {m:.1f} +- {sd:.1f} | {n} | {labphi[0] if labphi else '-'} |")
    # Ranking at each stress against the lab's (plates with a lab row and a DEM cell).
    out += ["", "| sigma_n (kPa) | plates | DEM ranking (low to high peak) | lab ranking | Spearman rho | 5-95 % (seed resampling) |",
            "|---|---|---|---|---|---|"]
    import random
    rng = random.Random(2026)
    for s in stresses:
        ps = [p for p in plates if (p, s) in runs and (p, s) in lab]
        if len(ps) < 3:
            continue
        labmid = [0.5 * (float(lab[(p, s)]["peak_shear_stress_min_kPa"]) + float(lab[(p, s)]["peak_shear_stress_max_kPa"])) for p in ps]
        dem = [mean_sd([v[0] for v in runs[(p, s)].values()])[0] for p in ps]
        rho = spearman(dem, labmid)
        boot = []
        for _ in range(BOOTSTRAP):
            d = []
            for p in ps:
                v = [x[0] for x in runs[(p, s)].values()]
                d.append(sum(rng.choice(v) for _ in v) / len(v))
            boot.append(spearman(d, labmid))
        boot = sorted(b for b in boot if not math.isnan(b))
        lo = boot[int(0.05 * len(boot))] if boot else float("nan")
        hi = boot[int(0.95 * len(boot)) - 1] if boot else float("nan")
        order = lambda vals: ", ".join(p for _, p in sorted(zip(vals, ps)))
        out.append(f"| {s:g} | {len(ps)} | {order(dem)} | {order(labmid)} | {rho:+.2f} | {lo:+.2f} to {hi:+.2f} |")
    other = {}
    if args.compare:
        other = read_record(args.compare, args.density)
        out += compare_table(runs, other, args.label, args.compare_label)
    with open(args.out, "w") as f:
        f.write("\n".join(out) + "\n")
    print(f"wrote {args.out}")
    if args.plot:
        plt = plot_common.pyplot(PROG)
        if plt is None:
            return 1
        fig, axes = plt.subplots(1, len(stresses), figsize=(4.2 * len(stresses), 3.8), squeeze=False)
        for ax, s in zip(axes[0], stresses):
            for k, p in enumerate(plates):
                if (p, s) in lab:
                    lo = float(lab[(p, s)]["peak_shear_stress_min_kPa"])
                    hi = float(lab[(p, s)]["peak_shear_stress_max_kPa"])
                    ax.fill_between([k - 0.3, k + 0.3], lo, hi, color="0.8", label="lab range" if k == 0 else None)
                for rec, dx, colour, name in ((runs, 0.0, "C0", args.label), (other, 0.15, "C1", args.compare_label)):
                    if (p, s) in rec:
                        m, sd, n = mean_sd([v[0] for v in rec[(p, s)].values()])
                        ax.errorbar(k + dx, m, yerr=sd if n > 1 else None, fmt="o", color=colour, capsize=3,
                                    label=(f"DEM, {name} (mean +- sd over seeds)" if other else
                                           "DEM (mean +- sd over seeds)") if k == 0 else None)
            ax.set_xticks(range(len(plates)), plates)
            ax.set_title(f"{s:g} kPa")
            ax.set_ylabel("peak shear stress (kPa)")
        axes[0][0].legend(fontsize=8)
        fig.tight_layout()
        return plot_common.save(fig, args.plot, PROG, 120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
