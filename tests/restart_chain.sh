#!/bin/sh
# A restart chain: runs a direct shear to its end through every stop its .prm lists
# (Checkpoint/stop at step: a checkpoint and exit 4, as on SIGTERM; Checkpoint/kill at step:
# SIGKILL some steps after a checkpoint, leaving rows and frames past it), each time
# continuing with --restart, optionally one more stop by a real SIGTERM from outside, and
# then compares the outputs with those of an uninterrupted run byte for byte.
#
# usage: restart_chain.sh DIRECT_SHEAR PRM FOLDER REFERENCE_FOLDER MIN_STOPS MIN_KILLS
#        [--continue] [--sigterm SECONDS] [FILE...]
# REFERENCE_FOLDER "-": no comparison here (separate tests compare); FILEs: compared,
# relative to the folders (default shear.csv); --continue: the folder holds a stopped run
# already, the chain begins with a restart.
set -u
ds=$1 prm=$2 folder=$3 ref=$4 min_stops=$5 min_kills=$6
shift 6
sigterm="" continue=""
if [ "${1:-}" = "--continue" ]; then continue=1; shift; fi
if [ "${1:-}" = "--sigterm" ]; then sigterm=$2; shift 2; fi
files=${*:-shear.csv}
log=$folder.log
: > "$log"
runs=0 stops=0 kills=0 terms=0
start=$(date +%s)
if [ -n "$continue" ]; then
  "$ds" "$prm" --restart >> "$log" 2>&1
else
  rm -rf "$folder"
  "$ds" "$prm" >> "$log" 2>&1
fi
rc=$?
while :; do
  runs=$((runs + 1))
  case $rc in
    0) break ;;
    4) stops=$((stops + 1)) ;;
    137) kills=$((kills + 1)) ;;
    *) echo "restart_chain: run $runs exited with $rc"; tail -n 5 "$log"; exit 1 ;;
  esac
  if [ $runs -gt 100 ]; then echo "restart_chain: more than 100 runs; stopping"; exit 1; fi
  # Once (the third restart): a real SIGTERM from outside at a time nobody chose.
  if [ -n "$sigterm" ] && [ $runs -eq 3 ]; then
    "$ds" "$prm" --restart >> "$log" 2>&1 &
    pid=$!
    sleep "$sigterm"
    kill -TERM $pid 2> /dev/null && terms=1
    wait $pid
    rc=$?
    [ $rc -eq 4 ] && stops=$((stops - 1))  # counted as the SIGTERM stop below
    [ $rc -eq 4 ] || terms=0
    [ $rc -eq 4 ] && echo "restart_chain: run $((runs + 1)) stopped by SIGTERM" >> "$log"
    continue
  fi
  "$ds" "$prm" --restart >> "$log" 2>&1
  rc=$?
done
echo "restart_chain: $runs runs ($stops stops at a step, $kills kills after a checkpoint, $terms SIGTERM from outside) in $(($(date +%s) - start)) s"
status=0
if [ $stops -lt "$min_stops" ] || [ $kills -lt "$min_kills" ]; then
  echo "restart_chain: expected at least $min_stops stops and $min_kills kills"
  status=1
fi
[ "$ref" = "-" ] && exit $status
for f in $files; do
  if cmp -s "$ref/$f" "$folder/$f"; then
    echo "restart_chain: $f identical to the uninterrupted run's"
  else
    echo "restart_chain: $f differs from the uninterrupted run's:"
    cmp "$ref/$f" "$folder/$f" | head -n 1
    diff "$ref/$f" "$folder/$f" | head -n 6
    status=1
  fi
done
exit $status
