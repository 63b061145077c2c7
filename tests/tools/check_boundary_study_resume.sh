#!/usr/bin/env bash
# scripts/boundary_study.sh resumes after an interruption: on a small stand-in base
# (tests/inputs/boundary_study_standin.prm, whose runs each stop once with a checkpoint, as
# SIGTERM would) the baseline rigid-fixed and the case gypsum-spring (FE plates, spring cap,
# from the baseline's specimen) of seed 1 are taken to their end by calling the same command
# again after each stop (exit status 4); each stop leaves a checkpoint and the next call
# continues it with --restart; both runs are recorded once and reported with the case's
# effect; another call skips both; the record alone (run folders gone) makes the report; a
# record of another base file is refused. While another process holds a run's lock the call
# leaves that run alone (exit status 75; with JOBS 2 the case, whose specimen is there, goes
# on beside it). With JOBS 2 the case starts in the first call, as
# soon as the baseline has written its specimen, beside the baseline.
# Usage: check_boundary_study_resume.sh SOURCE_DIR DIRECT_SHEAR WORK_DIR [JOBS]
set -uo pipefail
src=$1 ds=$2 work=$3 jobs=${4:-1}
rm -rf "$work" "$work.cells.csv"
run() {
  GB_DIRECT_SHEAR=$ds GB_BOUNDARY_BASE=$src/tests/inputs/boundary_study_standin.prm \
    bash "$src/scripts/boundary_study.sh" --cases rigid-fixed,gypsum-spring --seeds 1 --jobs "$jobs" "$@" "$work"
}
log=""
rc=4
for call in 1 2 3 4 5; do
  out=$(run 2>&1)
  rc=$?
  log="$log
== call $call (exit $rc)
$out"
  [ "$rc" -eq 4 ] || break
  [ -f "$(ls "$work"/*/checkpoint.ckpt 2>/dev/null | head -n1)" ] || { echo "$log"; echo "call $call stopped without a checkpoint"; exit 1; }
  if [ "$call" = 1 ]; then
    if [ "$jobs" = 2 ]; then
      grep -q "gypsum-spring-s1: starting" <<< "$out" ||
        { echo "$log"; echo "with --jobs 2 the case did not start beside its baseline"; exit 1; }
    fi
    # A run whose lock another process holds is left alone.
    out=$(flock "$work/rigid-fixed-s1.lock" env GB_DIRECT_SHEAR="$ds" \
      GB_BOUNDARY_BASE="$src/tests/inputs/boundary_study_standin.prm" bash "$src/scripts/boundary_study.sh" \
      --cases rigid-fixed,gypsum-spring --seeds 1 --jobs "$jobs" "$work" 2>&1)
    lrc=$?
    log="$log
== call $call, the baseline locked (exit $lrc)
$out"
    [ "$lrc" -eq 75 ] && grep -q "stage rigid-fixed-s1: another process is running it" <<< "$out" ||
      { echo "$out"; echo "a locked run: exit status $lrc, expected 75 and the reason"; exit 1; }
    grep -q "rigid-fixed-s1: continuing" <<< "$out" && { echo "$out"; echo "the locked run was continued"; exit 1; }
  fi
done
[ "$rc" -eq 0 ] || { echo "$log"; echo "the study did not finish (last exit status $rc)"; exit 1; }
for name in rigid-fixed-s1 gypsum-spring-s1; do
  grep -q "$name: continuing from" <<< "$log" || { echo "$log"; echo "$name was never continued from a checkpoint"; exit 1; }
done
for c in rigid-fixed gypsum-spring; do
  [ "$(grep -c "^$c,quick,1," "$work/cells.csv")" -eq 1 ] || { cat "$work/cells.csv"; echo "$c is not recorded once"; exit 1; }
done
grep -q '^| gypsum-spring | 1 |' "$work/boundary_study.md" || { cat "$work/boundary_study.md"; echo "no gypsum-spring row in the report"; exit 1; }
# Another call finds both recorded.
out=$(run 2>&1) || { echo "$out"; exit 1; }
grep -q "gypsum-spring-s1: recorded earlier" <<< "$out" || { echo "$out"; echo "the last call did not skip the runs"; exit 1; }
# The record alone (the run folders deleted, as in a fresh checkout) makes the report.
mv "$work/cells.csv" "$work.cells.csv"
rm -rf "$work"
out=$(run --record "$work.cells.csv" 2>&1) || { echo "$out"; echo "the call with --record failed"; exit 1; }
grep -q '^| rigid-fixed | 1 |' "$work/boundary_study.md" || { cat "$work/boundary_study.md"; echo "no report from the record"; exit 1; }
# A record of another base file is refused before anything runs.
sed -i '1s/sha256 [0-9a-f]*/sha256 0000000000000000/' "$work.cells.csv"
out=$(run --record "$work.cells.csv" 2>&1)
rc=$?
[ "$rc" -eq 2 ] && grep -q "holds runs of another base file" <<< "$out" ||
  { echo "$out"; echo "a record of another base: exit status $rc, expected 2 and the reason"; exit 1; }
rm -f "$work.cells.csv"
echo "check_boundary_study_resume (jobs $jobs): stopped, continued, recorded, skipped, reported from the record, other base refused, locked run left alone"
