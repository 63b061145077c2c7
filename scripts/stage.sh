# One resumable stage of a study: a direct_shear run in its own folder, skipped when it
# finished earlier, continued with --restart when it left a checkpoint. Sourced by the study
# scripts (scripts/chapter4.sh, scripts/plate_study.sh), which set
#   GB_STAGE_DS      the direct_shear executable
#   GB_STAGE_FOLDER  the study folder (each stage writes NAME.prm, NAME.log, NAME/, NAME.done)
# and, optionally, GB_STAGE_QUIET=1 (output to the log only, for stages side by side) and
# GB_STAGE_RANKS=N (each stage as one run on N MPI ranks, mpirun -np N; default 1, serial).

# gb_stage NAME BASE.prm [extra .prm text]: returns the run's exit status (0 when done).
gb_stage() {
  local name=$1 base=$2 extra=${3:-}
  local folder=$GB_STAGE_FOLDER
  [ -f "$folder/$name.done" ] && { echo "== $name: done earlier ($folder/$name.log)"; return 0; }
  # One process at a time on a stage: NAME.lock is held (flock) while the run goes on, by
  # the run too, so that a second call of the study on the same folder leaves it alone.
  local lock
  exec {lock}>> "$folder/$name.lock"
  if ! flock -n "$lock"; then
    exec {lock}>&-
    echo "stage $name: another process is running it ($folder/$name.lock is held); not started here" >&2
    return 75
  fi
  cat > "$folder/$name.prm" <<EOF
include $base
$extra
subsection Output
  set folder = $folder/$name
end
EOF
  local args=("$folder/$name.prm")
  if [ -f "$folder/$name/checkpoint.ckpt" ]; then
    args+=(--restart)
    echo "== $name: continuing from $folder/$name/checkpoint.ckpt (log: $folder/$name.log)"
  else
    rm -rf "${folder:?}/$name"
    echo "== $name: starting (log: $folder/$name.log)"
  fi
  local rc launch=() t0=$SECONDS
  [ "${GB_STAGE_RANKS:-1}" -gt 1 ] && launch=(mpirun -np "$GB_STAGE_RANKS")
  # NAME.wall gets the wall time (s) of every call that worked on the stage, an interrupted
  # one included (SIGTERM or Ctrl-C reach the run, which checkpoints, and then this trap).
  trap 'echo $((SECONDS - t0)) >> "$folder/$name.wall"; exit 143' TERM
  trap 'echo $((SECONDS - t0)) >> "$folder/$name.wall"; exit 130' INT
  set +e
  if [ "${GB_STAGE_QUIET:-0}" = 1 ]; then
    "${launch[@]}" "$GB_STAGE_DS" "${args[@]}" >> "$folder/$name.log" 2>&1
    rc=$?
  else
    "${launch[@]}" "$GB_STAGE_DS" "${args[@]}" 2>&1 | tee -a "$folder/$name.log"
    rc=${PIPESTATUS[0]}
  fi
  set -e
  trap - TERM INT
  exec {lock}>&-
  echo $((SECONDS - t0)) >> "$folder/$name.wall"
  if [ "$rc" -ne 0 ]; then
    echo "stage $name stopped with exit status $rc; run the command again to continue" >&2
    return "$rc"
  fi
  echo "== $name: finished ($(grep -m1 'analysis: peak' "$folder/$name.log" || echo "see $folder/$name.log"))"
  touch "$folder/$name.done"
}

# Shared by the seeded study scripts (plate_study.sh, boundary_study.sh).

# gb_check_seeds PROG LIST: exits 2 naming LIST unless it is a comma-separated list of
# positive integers; sets seed_list.
gb_check_seeds() {
  local prog=$1 seeds=$2 s
  IFS=, read -ra seed_list <<< "$seeds"
  [ ${#seed_list[@]} -gt 0 ] || { echo "$prog: --seeds: empty list" >&2; exit 2; }
  for s in "${seed_list[@]}"; do
    [[ $s =~ ^[1-9][0-9]*$ ]] || { echo "$prog: --seeds: '$s' is not a positive integer (list: '$seeds')" >&2; exit 2; }
  done
}

# gb_check_record PROG RECORD HEAD WHAT: exits 2 when RECORD exists with another first line
# (WHAT names its rows: cells, runs).
gb_check_record() {
  local prog=$1 record=$2 head=$3 what=$4
  if [ -f "$record" ] && [ "$(head -n1 "$record")" != "$head" ]; then
    echo "$prog: --record: '$record' holds $what of another base file (its first line: '$(head -n1 "$record")'; this run's: '$head'); name another record file" >&2
    exit 2
  fi
}

# gb_stage_executable: GB_STAGE_DS from GB_DIRECT_SHEAR (the tests: nothing installed or
# built), else the missing packages installed and the build folder (GB_BUILD) built.
gb_stage_executable() {
  if [ -n "${GB_DIRECT_SHEAR:-}" ]; then
    GB_STAGE_DS=$GB_DIRECT_SHEAR
  else
    local build="$GB_ROOT/${GB_BUILD:-build}"
    gb_install_missing
    gb_build "$build" > /dev/null
    GB_STAGE_DS="$build/scenarios/direct_shear/direct_shear"
  fi
}
