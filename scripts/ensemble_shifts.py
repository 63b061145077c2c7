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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("stores", nargs="+")
    ap.add_argument("--library", required=True)
    ap.add_argument("--stress", type=float, default=50.0, help="normal stress (kPa)")
    ap.add_argument("--out", help="markdown file (default: standard output)")
    a = ap.parse_args()
    effects = read_library(a.library)
    plain = {"Particles/seed", "Preparation/normal stress", "Shear/frame interval", "Checkpoint/specimen"}
    base_peak = defaultdict(dict)  # baseline -> seed -> peak
    shifted = defaultdict(lambda: defaultdict(dict))  # (baseline, effect) -> magnitude -> seed -> peak
    for path in a.stores:
        for base, s, p in read_store(path):
            if abs(float(s.get("Preparation/normal stress", "nan")) - a.stress * 1e3) > 1e-6:
                continue
            seed = int(s["Particles/seed"])
            extra = {k: v for k, v in s.items() if k not in plain}
            hits = [k for k in extra if k in effects]
            if not extra:
                base_peak[base][seed] = p
            elif len(hits) == 1:
                shifted[(base, effects[hits[0]])][extra[hits[0]]][seed] = p
    if not base_peak:
        fail(f"no baseline run at {a.stress:g} kPa in {', '.join(a.stores)}")
    out = [f"Paired shifts of the peak at {a.stress:g} kPa (effect run minus the baseline run of the same seed; "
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
    text = "\n".join(out) + "\n"
    if a.out:
        open(a.out, "w").write(text)
        print(f"wrote {a.out}")
    else:
        print(text, end="")


if __name__ == "__main__":
    main()
