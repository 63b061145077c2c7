#!/usr/bin/env python3
"""Paired effect shifts of the peak from diagnosis result stores, per baseline model.

    scripts/ensemble_shifts.py --library scenarios/diagnose/effects_blind_study.lib \
        --stress 50 data/diagnosis_store/blind_tiny.csv.gz data/diagnosis_store/blind_quick.csv.gz

For every baseline found in the stores (each run names its baseline and parameters) and every
effect of the library: at each magnitude the mean over seeds of the peak of the effect run
minus the peak of the baseline run of the same seed (common random numbers: both shear the same
specimen for a shear-stage effect), with its standard error, and the baseline's seed sd (the sd
of one specimen). Peak: the largest shear stress after a 0.1 mm centred moving average, as the
plate study's tables. Where two baselines are given, a second table sets their shifts side by
side at the magnitudes both ran: the check that an effect shifts both sizes alike, which the
reference-model correction of docs/diagnosis.md assumes.

--stress takes a comma-separated list (the tables of each stress in turn). With --scales
REPORT.md (a diagnose report whose library was carried to the reference model by a scale per
effect, Ensemble/reference effect seeds), a last table compares, at every magnitude other than
the one the scale was measured at (held out), the reference model's shift with the library's
shift alone (rho = 1, the constant offset) and scaled by the report's rho of that effect and
stress, each as z = (prediction - reference) / its standard error, with the root mean square
of z and the count of |z| > 2 over all the stresses, and over the comparisons whose reference
shift exceeds 2 standard errors.
"""
import argparse
import gzip
import math
import re
import sys
from collections import defaultdict

from plate_table import SMOOTHING_MM, smoothed_peak  # the plate study's peak definition

PROG = "ensemble_shifts.py"


def fail(msg):
    print(f"{PROG}: {msg}", file=sys.stderr)
    sys.exit(2)


def read_library(path):
    """{parameter path: effect name} of an effect library."""
    out, name = {}, None
    try:
        lines = open(path).read().splitlines()
    except OSError as err:
        fail(f"{path}: {err.strerror}")
    for line in lines:
        line = line.split("#", 1)[0].strip()
        if line.startswith("effect "):
            name = line.split()[1]
        elif name and line.startswith("parameter"):
            out[line.split("=", 1)[1].strip()] = name
    if not out:
        fail(f"{path}: no effect with a parameter")
    return out


def settings_of(prm):
    """{'Sub/entry': value} of a run's parameter text (nested subsections joined by '/')."""
    path, out = [], {}
    for line in prm.splitlines():
        t = line.strip()
        if t.startswith("subsection "):
            path.append(t[len("subsection "):].strip())
        elif t == "end":
            path.pop()
        elif t.startswith("set "):
            k, v = t[4:].split("=", 1)
            out["/".join(path + [k.strip()])] = v.strip()
    return out


def peak(csv_text, where):
    rows = [r for r in csv_text.splitlines() if r.strip()]
    head = rows[0].split(",")
    try:
        ix, iy = head.index("shear_displacement_mm"), head.index("shear_stress_kPa")
    except ValueError:
        fail(f"{where}: no shear_displacement_mm and shear_stress_kPa columns")
    x, y = [], []
    for r in rows[1:]:
        f = r.split(",")
        x.append(float(f[ix]))
        y.append(float(f[iy]))
    return smoothed_peak(x, y)


def read_store(path):
    """(baseline, settings, peak) of every run of a store."""
    try:
        text = gzip.open(path, "rt").read()
    except OSError as err:
        fail(f"{path}: {err}")
    if not text.startswith("# diagnosis result store"):
        fail(f"{path}: not a result store")
    runs = []
    for m in re.finditer(r"^run (\w+)\n(.*?)^end\n", text, re.S | re.M):
        base, prm, csv = "", [], []
        for line in m.group(2).splitlines():
            if line.startswith("baseline ") and not csv:
                base = line[9:]
            elif line.startswith("prm ") and not csv:
                prm.append(line[4:])
            else:
                csv.append(line)
        if not base or not prm:
            fail(f"{path}: run {m.group(1)} names no baseline or parameters (a store recorded before they were kept)")
        runs.append((base, settings_of("\n".join(prm)), peak("\n".join(csv), f"{path}: run {m.group(1)}")))
    return runs


def mean_sd(v):
    m = sum(v) / len(v)
    return m, (math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else float("nan"))


def read_scales(path):
    """(reference model, {effect: (magnitude run, {stress: (rho, sd)})}) of a diagnose report."""
    try:
        text = open(path).read()
    except OSError as err:
        fail(f"{path}: {err.strerror}")
    m = re.search(r"The library is corrected to `([^`]+)`", text)
    head = re.search(r"^\| effect \| magnitude run \| paired seeds \|(.*)$", text, re.M)
    if not m or not head:
        fail(f"{path}: no reference scale table (a report of a diagnosis with Ensemble/reference effect seeds > 0)")
    stresses = [float(x) for x in re.findall(r"rho at ([0-9.]+) kPa", head.group(1))]
    scales = {}
    for line in text[head.end():].splitlines()[2:]:
        if not line.startswith("| "):
            break
        c = [x.strip() for x in line.strip().strip("|").split("|")]
        rho = {}
        for st, cell in zip(stresses, c[3:]):
            r = re.match(r"([-0-9.e+]+) \+- ([0-9.e+]+)", cell)
            rho[st] = (float(r.group(1)), float(r.group(2)))
        scales[c[0]] = (float(c[1]), rho)
    return m.group(1), scales


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("stores", nargs="+")
    ap.add_argument("--library", required=True)
    ap.add_argument("--stress", default="50", help="normal stress (kPa), or a comma-separated list")
    ap.add_argument("--scales", metavar="REPORT", help="a diagnose report with the reference scale per effect")
    ap.add_argument("--out", help="markdown file (default: standard output)")
    a = ap.parse_args()
    try:
        stresses = [float(x) for x in a.stress.split(",")]
    except ValueError:
        fail(f"--stress: '{a.stress}' is not a number or a comma-separated list of numbers")
    effects = read_library(a.library)
    scales = read_scales(a.scales) if a.scales else None
    runs = [r for path in a.stores for r in read_store(path)]
    out, held = [], []
    for stress in stresses:
        text, table = shift_tables(runs, effects, stress, a.stores)
        out += text
        if scales:
            held += held_out(table, scales, stress)
    if scales:
        ref = scales[0]
        out += ["", f"Held out (every magnitude but the one each scale was measured at): the shift of {ref} against "
                "the library's alone (rho = 1) and scaled by the report's rho; z = (prediction - reference) / standard "
                "error.", "", "| stress (kPa) | effect | magnitude | reference shift (kPa) | library shift (kPa) | rho | "
                "z, rho = 1 | z, scaled |", "|---|---|---|---|---|---|---|---|"]
        for h in held:
            out.append(f"| {h[0]:g} | {h[1]} | {h[2]} | {h[3]:+.2f} +- {h[4]:.2f} | {h[5]:+.2f} +- {h[6]:.2f} | "
                       f"{h[7]:.3g} | {h[8]:+.2f} | {h[9]:+.2f} |")
        big = [h for h in held if abs(h[3]) > 2 * h[4]]
        for what, rows in (("all", held), ("where the reference shift exceeds 2 standard errors", big)):
            if rows:
                out.append("")
                for col, name in ((8, "rho = 1"), (9, "scaled")):
                    zs = [h[col] for h in rows]
                    out.append(f"{what} ({len(rows)}), {name}: rms z {math.sqrt(sum(z * z for z in zs) / len(zs)):.2f}, "
                               f"|z| > 2 in {sum(abs(z) > 2 for z in zs)}")
    text = "\n".join(out) + "\n"
    if a.out:
        open(a.out, "w").write(text)
        print(f"wrote {a.out}")
    else:
        print(text, end="")


def held_out(table, scales, stress):
    """Rows (stress, effect, magnitude, ref shift, se, library shift, se, rho, z at rho 1, z scaled)."""
    ref, eff_scales = scales
    rows = []
    for (b, eff, mag), (d_ref, se_ref, _) in sorted(table.items(), key=lambda kv: (kv[0][1], float(kv[0][2]))):
        if b != ref or eff not in eff_scales:
            continue
        lib = [v for (b2, e2, m2), v in table.items() if b2 != ref and e2 == eff and m2 == mag]
        run_at, rho = eff_scales[eff]
        if not lib or abs(float(mag) - run_at) <= 1e-9 * max(1.0, abs(run_at)) or stress not in rho:
            continue
        d_lib, se_lib, _ = lib[0]
        r, r_sd = rho[stress]
        if math.hypot(se_ref, se_lib) == 0:
            continue
        z1 = (d_lib - d_ref) / math.hypot(se_lib, se_ref)
        zs = (r * d_lib - d_ref) / math.sqrt((r * se_lib) ** 2 + (d_lib * r_sd) ** 2 + se_ref ** 2)
        rows.append((stress, eff, mag, d_ref, se_ref, d_lib, se_lib, r, z1, zs))
    return rows


def shift_tables(runs, effects, stress, stores):
    """The markdown lines of one stress's tables and its {(baseline, effect, magnitude): (shift, se, seed sd)}."""
    plain = {"Particles/seed", "Preparation/normal stress", "Shear/frame interval", "Checkpoint/specimen"}
    base_peak = defaultdict(dict)  # baseline -> seed -> peak
    shifted = defaultdict(lambda: defaultdict(dict))  # (baseline, effect) -> magnitude -> seed -> peak
    for base, s, p in runs:
        if abs(float(s.get("Preparation/normal stress", "nan")) - stress * 1e3) > 1e-6:
            continue
        seed = int(s["Particles/seed"])
        extra = {k: v for k, v in s.items() if k not in plain}
        hits = [k for k in extra if k in effects]
        if not extra:
            base_peak[base][seed] = p
        elif len(hits) == 1:
            shifted[(base, effects[hits[0]])][extra[hits[0]]][seed] = p
    if not base_peak:
        fail(f"no baseline run at {stress:g} kPa in {', '.join(stores)}")
    out = [f"Paired shifts of the peak at {stress:g} kPa (effect run minus the baseline run of the same seed; "
           f"mean +- standard error over the seeds; peak after a {SMOOTHING_MM} mm moving average).", ""]
    table = {}
    for base in sorted(base_peak):
        m, sd = mean_sd(list(base_peak[base].values()))
        out += [f"**{base}**: baseline peak {m:.2f} kPa, seed sd {sd:.2f} kPa over {len(base_peak[base])} seeds.", "",
                "| effect | magnitude | seeds | shift (kPa) | shift / seed sd |", "|---|---|---|---|---|"]
        for (b, eff), mags in sorted(shifted.items()):
            if b != base:
                continue
            for mag in sorted(mags, key=float):
                d = [p - base_peak[base][s] for s, p in mags[mag].items() if s in base_peak[base]]
                if len(d) < 2:
                    continue
                dm, dsd = mean_sd(d)
                se = dsd / math.sqrt(len(d))
                table[(base, eff, mag)] = (dm, se, sd)
                out.append(f"| {eff} | {mag} | {len(d)} | {dm:+.2f} +- {se:.2f} | {dm / sd:+.2f} |")
        out.append("")
    bases = sorted(base_peak)
    if len(bases) == 2:
        b1, b2 = bases
        out += [f"Side by side ({b1} against {b2}; z of the difference = difference / sqrt(se1^2 + se2^2)):", "",
                f"| effect | magnitude | shift {b1} (kPa) | shift {b2} (kPa) | difference ({b2} - {b1}) | z |", "|---|---|---|---|---|---|"]
        for (b, eff, mag), (d1, s1, _) in sorted(table.items(), key=lambda kv: (kv[0][0], kv[0][1], float(kv[0][2]))):
            if b != b1 or (b2, eff, mag) not in table:
                continue
            d2, s2, _ = table[(b2, eff, mag)]
            if math.hypot(s1, s2) == 0:  # the baseline itself (magnitude at the baseline's value)
                continue
            z = (d2 - d1) / math.hypot(s1, s2)
            out.append(f"| {eff} | {mag} | {d1:+.2f} +- {s1:.2f} | {d2:+.2f} +- {s2:.2f} | {d2 - d1:+.2f} | {z:+.1f} |")
        out.append("")
    return out, table


if __name__ == "__main__":
    main()
