#!/usr/bin/env python3
"""Checks that the project's rooms include only what they may (docs/architecture.md).

For each source file of a room, the project headers it reaches (its includes, followed
transitively through project headers) must not belong to a forbidden room, and the files of
rooms that must stay free of deal.II must not include it directly.
Usage: check_rooms.py SOURCE_ROOT. Prints every violation and exits 1 if there is one.
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^">]+)[">]', re.M)

# room -> (rooms whose headers it must not reach, header files it must not reach)
RULES = {
    "dem": ({"io", "lab", "fem", "coupling", "analysis", "scenarios"}, set()),
    "io": ({"lab", "fem", "coupling", "analysis", "scenarios"}, set()),
    "lab": ({"analysis", "scenarios"}, set()),
    "fem": ({"coupling", "analysis", "scenarios"}, {"lab/direct_shear.h"}),
    "coupling": ({"analysis", "scenarios"}, {"lab/direct_shear.h", "lab/compliant_boundary.h"}),
    "analysis": ({"dem", "io", "lab", "fem", "coupling", "scenarios"}, set()),
}
# Headers every room may reach: the one error hierarchy, the constants and mixing rules, and
# the number formatter (all self-contained).
SHARED = {"dem/errors.h", "dem/constants.h", "io/number_format.h"}
# Files that may include deal.II directly; everything else in these rooms may not.
DEALII_ALLOWED = {"io/parameters.cc"}
DEALII_FREE_ROOMS = {"dem", "io", "lab", "coupling", "analysis"}


def project_includes(rel):
    path = ROOT / rel
    if not path.is_file():
        return []
    return [i for i in INCLUDE.findall(path.read_text(errors="replace")) if (ROOT / i).is_file()]


def closure(rel):
    seen, stack = set(), [rel]
    while stack:
        for inc in project_includes(stack.pop()):
            if inc not in seen:
                seen.add(inc)
                stack.append(inc)
    return seen


violations = []
for room, (bad_rooms, bad_files) in RULES.items():
    for path in sorted((ROOT / room).glob("*")):
        if path.suffix not in (".h", ".cc"):
            continue
        rel = f"{room}/{path.name}"
        for inc in sorted(closure(rel)):
            if inc not in SHARED and (inc.split("/")[0] in bad_rooms or inc in bad_files):
                violations.append(f"{rel} reaches {inc} (room '{room}' must not)")
        if room in DEALII_FREE_ROOMS and rel not in DEALII_ALLOWED:
            for inc in INCLUDE.findall(path.read_text(errors="replace")):
                if inc.startswith("deal.II/"):
                    violations.append(f"{rel} includes <{inc}> (room '{room}' is deal.II-free)")

for v in violations:
    print(v)
print(f"check_rooms: {len(violations)} violation(s) in {ROOT}")
sys.exit(1 if violations else 0)
