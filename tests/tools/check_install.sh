#!/usr/bin/env bash
# Installs the build tree into a fresh prefix, builds the out-of-tree example scenario
# (docs/example_scenario) against the installed package with find_package, runs it, and
# checks that an installed executable finds its resources without the source tree.
# Usage: check_install.sh BUILD_DIR SOURCE_DIR WORK_DIR
set -euo pipefail
build=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
prefix="$work/prefix"
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
# The example, built against the installed package only.
cmake -S "$src/docs/example_scenario" -B "$work/example" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" > "$work/configure.log"
cmake --build "$work/example" -j 2 > "$work/build.log"
out=$("$work/example/oedometer" 200)
echo "$out"
rows=$(echo "$out" | tail -n +2 | wc -l)
[ "$rows" -eq 10 ] || { echo "check_install: expected 10 rows, got $rows"; exit 1; }
# The last row's stress is positive and finite: the piston pressed the specimen.
echo "$out" | tail -1 | awk -F, '{ if (!($2 > 0 && $2 < 1e9)) exit 1 }' ||
  { echo "check_install: piston stress not positive"; exit 1; }
# An installed executable finds the shipped lab table and material cards with the source
# tree out of reach (GB_DATA_DIR unset, run from an empty folder).
mkdir -p "$work/run" && cd "$work/run"
share="$prefix/share/granular-boundaries"
test -f "$share/data/lab_tables.csv"
test -f "$share/scripts/plot_shear.py"
env -u GB_DATA_DIR "$prefix/bin/direct_shear" --print-parameters > params.txt
grep -q "subsection Box" params.txt
echo "check_install: installed package and example scenario work ($prefix)"
