#!/usr/bin/env python3
"""Write the synthetic load-displacement curve data/characterization/synthetic_specimen1.csv.

    python3 scripts/synthetic_compression_curve.py [--out FILE] [--seed 1] [--noise 2.0]

The dissertation prints no raw compression curve, only the fitted parameters of each sphere
(Figs. 5.15-5.18). This script builds a curve from those of specimen 1 (d = 11.98 mm,
E = 2400 MPa, nu = 0.27, steel platen 200 GPa / 0.27, RMS_f = 0.002 mm, plastic displacement
0.015 mm per contact, crushing load 1988 N) so that `characterize` has an example to fit:

- the platen approach delta is the sum of the two equal contacts (top and bottom platen):
  N = K ((delta - delta_p) / 2)^1.5 with K = 4/3 R^0.5 E* (Eq. 2.10) and the offset
  delta_p = 2 x 0.015 mm;
- below the Greenwood-Tripp threshold N_GT = 100 RMS_f E* (2 R RMS_f)^0.5 (Eq. 2.12) the rough
  contact seats more softly: N = N_GT ((delta - delta_s) / (delta_GT - delta_s))^m, starting
  0.02 mm before delta_p, with m chosen so that load and slope are continuous at N_GT;
- Gaussian noise of standard deviation --noise N (seeded) on the load, none on the
  displacement (0.002 mm steps);
- the sphere crushes at 1988 N: the two samples after the peak drop to 30 % and 5 % of it.
"""

import argparse
import math
import random

D_MM, E_MPA, NU = 11.98, 2400.0, 0.27
E_PLATEN_MPA, NU_PLATEN = 200000.0, 0.27
RMS_F_MM, DELTA_PM_MM, N_MAX_N = 0.002, 0.015, 1988.0
STEP_MM, SEAT_LEAD_MM = 0.002, 0.02


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="data/characterization/synthetic_specimen1.csv")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noise", type=float, default=2.0, help="load noise standard deviation (N)")
    args = ap.parse_args()

    r = D_MM / 2
    e_star = 1 / ((1 - NU**2) / E_MPA + (1 - NU_PLATEN**2) / E_PLATEN_MPA)  # Eq. 2.11, squared nu
    k = 4 / 3 * math.sqrt(r) * e_star                                   # Eq. 2.10
    n_gt = 100 * RMS_F_MM * e_star * math.sqrt(2 * r * RMS_F_MM)        # Eq. 2.12
    a = k / 2**1.5                      # two contacts in series: each takes half the approach
    dp = 2 * DELTA_PM_MM
    d_gt = dp + (n_gt / a) ** (2 / 3)
    d_s = dp - SEAT_LEAD_MM
    slope_gt = 1.5 * a * math.sqrt(d_gt - dp)
    m = slope_gt * (d_gt - d_s) / n_gt  # continuous slope at N_GT
    d_max = dp + (N_MAX_N / a) ** (2 / 3)

    rng = random.Random(args.seed)
    rows = []
    i = 0
    while True:
        d = i * STEP_MM
        if d > d_max:
            break
        if d <= d_s:
            n = 0.0
        elif d < d_gt:
            n = n_gt * ((d - d_s) / (d_gt - d_s)) ** m
        else:
            n = a * (d - dp) ** 1.5
        rows.append((d, n + rng.gauss(0.0, args.noise)))
        i += 1
    peak = max(n for _, n in rows)
    rows.append((i * STEP_MM, 0.30 * peak))
    rows.append(((i + 1) * STEP_MM, 0.05 * peak))

    with open(args.out, "w", encoding="utf-8") as f:
        f.write("# SYNTHETIC curve, not a measurement: built by scripts/synthetic_compression_curve.py\n")
        f.write("# from the fitted parameters of Kittu Fig. 5.15 specimen 1 (d 11.98 mm, E 2400 MPa,\n")
        f.write("# nu 0.27, steel platen 200 GPa / 0.27, RMS_f 0.002 mm, delta_p 0.015 mm per contact,\n")
        f.write(f"# N_max 1988 N); two contacts in series; load noise sd {args.noise:g} N, seed {args.seed}.\n")
        f.write(f"# Generator values: E* {e_star:.1f} MPa, K {k:.1f} MPa mm^0.5, N_GT {n_gt:.2f} N,\n")
        f.write(f"# platen offset {dp:.3f} mm, seating exponent {m:.3f}.\n")
        f.write("displacement_mm,load_N\n")
        for d, n in rows:
            f.write(f"{d:.4f},{n:.2f}\n")


if __name__ == "__main__":
    main()
