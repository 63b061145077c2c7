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
  local rc launch=()
  [ "${GB_STAGE_RANKS:-1}" -gt 1 ] && launch=(mpirun -np "$GB_STAGE_RANKS")
  set +e
  if [ "${GB_STAGE_QUIET:-0}" = 1 ]; then
    "${launch[@]}" "$GB_STAGE_DS" "${args[@]}" >> "$folder/$name.log" 2>&1
    rc=$?
  else
    "${launch[@]}" "$GB_STAGE_DS" "${args[@]}" 2>&1 | tee -a "$folder/$name.log"
    rc=${PIPESTATUS[0]}
  fi
  set -e
  if [ "$rc" -ne 0 ]; then
    echo "stage $name stopped with exit status $rc; run the command again to continue" >&2
    return "$rc"
  fi
  echo "== $name: finished ($(grep -m1 'analysis: peak' "$folder/$name.log" || echo "see $folder/$name.log"))"
  touch "$folder/$name.done"
}
