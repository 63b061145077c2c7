#!/usr/bin/env bash
# scripts/plate_study.sh resumes after an interruption: on a small stand-in base
# (tests/inputs/plate_study_standin.prm, which stops its run once with a checkpoint, as
# SIGTERM would), the first call stops with exit status 4 and leaves the checkpoint; the same
# command again continues the run with --restart, finishes it, records the cell and writes the
# report; a third call skips the recorded cell; a record kept elsewhere (--record) stands for the
# runs when the run folder is gone; a record of another base file is refused.
# Usage: check_plate_study_resume.sh SOURCE_DIR DIRECT_SHEAR WORK_DIR
set -uo pipefail
src=$1 ds=$2 work=$3
rm -rf "$work"
run() {
  GB_DIRECT_SHEAR=$ds GB_PLATE_BASE=$src/tests/inputs/plate_study_standin.prm \
    bash "$src/scripts/plate_study.sh" --plates N --stresses 50 --seeds 1 "$@" "$work"
}
run > /dev/null 2>&1
rc=$?
[ "$rc" -eq 4 ] || { echo "first call: exit status $rc, expected 4 (stopped with a checkpoint)"; exit 1; }
[ -f "$work/N-50-D-s1/checkpoint.ckpt" ] || { echo "first call left no checkpoint"; exit 1; }
[ ! -f "$work/N-50-D-s1.done" ] || { echo "first call marked the run done"; exit 1; }
out=$(run 2>&1) || { echo "$out"; echo "second call failed"; exit 1; }
grep -q "N-50-D-s1: continuing from" <<< "$out" || { echo "$out"; echo "second call did not restart"; exit 1; }
[ -f "$work/N-50-D-s1.done" ] || { echo "the run is not marked done"; exit 1; }
grep -q '^| N | 50 | 1 |' "$work/plate_study.md" || { cat "$work/plate_study.md"; echo "no N-50 row in the report"; exit 1; }
[ "$(grep -c '^N,50,D,1,' "$work/cells.csv")" -eq 1 ] || { cat "$work/cells.csv"; echo "the cell is not recorded once in cells.csv"; exit 1; }
# A third call finds everything recorded and only rewrites the report.
out=$(run 2>&1) || { echo "$out"; exit 1; }
grep -q "N-50-D-s1: recorded earlier" <<< "$out" || { echo "$out"; echo "third call did not skip the run"; exit 1; }
[ "$(grep -c '^N,50,D,1,' "$work/cells.csv")" -eq 1 ] || { cat "$work/cells.csv"; echo "the third call recorded the cell again"; exit 1; }
# The record alone (the run folder deleted, as in a fresh checkout) makes the report.
mv "$work/cells.csv" "$work.cells.csv"
rm -rf "$work"
out=$(run --record "$work.cells.csv" 2>&1) || { echo "$out"; echo "the call with --record failed"; exit 1; }
grep -q "N-50-D-s1: recorded earlier" <<< "$out" || { echo "$out"; echo "the call with --record ran the cell again"; exit 1; }
grep -q '^| N | 50 | 1 |' "$work/plate_study.md" || { cat "$work/plate_study.md"; echo "no N-50 row in the report made from the record"; exit 1; }
# A record of another base file is refused before anything runs.
sed -i '1s/sha256 [0-9a-f]*/sha256 0000000000000000/' "$work.cells.csv"
out=$(run --record "$work.cells.csv" 2>&1)
rc=$?
[ "$rc" -eq 2 ] && grep -q "holds cells of another base file" <<< "$out" ||
  { echo "$out"; echo "a record of another base: exit status $rc, expected 2 and the reason"; exit 1; }
rm -f "$work.cells.csv"
echo "check_plate_study_resume: stopped, continued, recorded, skipped, reported from the record, other base refused"
