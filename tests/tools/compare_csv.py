#!/usr/bin/env python3
"""Compares two CSV files with the same header value by value.

  compare_csv.py A.csv B.csv REL_TOL [ABS_TOL]

Exits 1 (naming the first row and column out of tolerance) unless both have the same
columns and rows and every pair of values agrees within REL_TOL relative to the larger
magnitude, or within ABS_TOL (default 0) absolutely.
"""
import csv
import sys


def main():
    if len(sys.argv) not in (4, 5):
        print(__doc__)
        return 2
    a_path, b_path, rel = sys.argv[1], sys.argv[2], float(sys.argv[3])
    abs_tol = float(sys.argv[4]) if len(sys.argv) == 5 else 0.0
    with open(a_path) as fa, open(b_path) as fb:
        a, b = list(csv.reader(fa)), list(csv.reader(fb))
    if not a or a[0] != b[0]:
        print(f"{a_path} and {b_path}: the headers differ")
        return 1
    if len(a) != len(b):
        print(f"{a_path} has {len(a) - 1} rows, {b_path} {len(b) - 1}")
        return 1
    worst = 0.0
    for row, (ra, rb) in enumerate(zip(a[1:], b[1:]), start=1):
        for col, (x, y) in enumerate(zip(ra, rb)):
            u, v = float(x), float(y)
            scale = max(abs(u), abs(v))
            if abs(u - v) > max(rel * scale, abs_tol):
                print(f"row {row}, column {a[0][col]}: {x} against {y} (allowed: relative {rel}, absolute {abs_tol})")
                return 1
            if scale > 0:
                worst = max(worst, abs(u - v) / scale)
    print(f"{len(a) - 1} rows x {len(a[0])} columns agree; largest relative difference {worst:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
