#!/usr/bin/env python3
"""Fails when a function of the direct shear procedure, or a scenario's main, is too long.

usage: check_function_length.py SOURCE_DIR

The direct shear procedure (lab/direct_shear*.cc) has no function over 80 lines and each
scenario's main (scenarios/*/*.cc) is under 80 lines (docs/architecture.md). A function is
taken as written in this project: its definition begins at column 0 and its body ends at
the next '}' in column 0; its length counts both lines.
"""
import glob
import os
import re
import sys

DEFINITION = re.compile(r"^[A-Za-z_][^;]*\(")
NOT_A_FUNCTION = re.compile(r"^(namespace|struct|class|using|template|typedef|enum|static_assert|#)")


def functions(path):
    """(first line number, length, first line) of each function defined at column 0."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        if DEFINITION.match(line) and not NOT_A_FUNCTION.match(line) and not line.rstrip().endswith(";"):
            j = i
            while j < len(lines) and not lines[j].startswith("}"):
                j += 1
            yield i + 1, j - i + 1, line.strip()
            i = j + 1
        else:
            i += 1


def main():
    root = sys.argv[1]
    failures = []
    for path in sorted(glob.glob(os.path.join(root, "lab", "direct_shear*.cc"))):
        for first, n, head in functions(path):
            if n > 80:
                failures.append(f"{os.path.relpath(path, root)}:{first}: {n} lines (allowed: 80): {head}")
    for path in sorted(glob.glob(os.path.join(root, "scenarios", "*", "*.cc"))):
        for first, n, head in functions(path):
            if head.startswith("int main(") and n >= 80:
                failures.append(f"{os.path.relpath(path, root)}:{first}: main has {n} lines (allowed: under 80)")
    for f in failures:
        print(f)
    if failures:
        sys.exit(1)
    print("function lengths: every direct shear function <= 80 lines, every scenario main < 80 lines")


if __name__ == "__main__":
    main()
