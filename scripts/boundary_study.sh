#!/usr/bin/env bash
# The boundary study (issue of cap tilt and plate compliance, docs/studies.md): for each seed
# one dense specimen is prepared and sheared on rigid plates with the cap fixed (the baseline,
# case rigid-fixed); every other case shears that same specimen (its specimen.ckpt) with
# another cap mode and plate material, so that a case's effect is a paired difference with
# the baseline of the same seed. Cases are MATERIAL-CAP: MATERIAL one of rigid, gypsum,
# photopolymer, steel (the FE material cards; compliant plates on the FE surface mesh, which
# the rigid plates use as a rigid mesh), CAP one of fixed, free, spring. Writes
# FOLDER/<case>-s<seed>/ per run, then FOLDER/boundary_study.md (every case's peak, e0,
# dilation and largest cap tilt with their seed scatter, and its effect against the baseline,
# paired by seed) and FOLDER/boundary_study.png.
#
#   scripts/boundary_study.sh [--cases LIST] [--seeds LIST] [--size quick|full] [--jobs N]
#                             [--record FILE] [--compare OTHER_RECORD] [FOLDER]
#                             (default FOLDER: runs/boundary_study_<size>)
#
# --cases LIST   comma-separated cases (default: rigid-fixed, rigid-free, rigid-spring,
#                gypsum-fixed, photopolymer-fixed); rigid-fixed always runs (it prepares)
# --seeds LIST   specimen seeds, positive integers (default: 1,2,3)
# --size S       quick (default: 2,000 spheres in the 26 mm box, boundary_study.prm) or full
#                (the laboratory's 63.5 mm box with 29,298 spheres, boundary_study_full.prm)
# --jobs N       1 (default) or 2 runs at a time (a seed's cases start once its baseline has
#                written the specimen, so two slots are used with one seed too)
# --record FILE  one CSV row per finished run (default FOLDER/cells.csv): a run with a row
#                there is not run again, and the report is made from it; a record made with
#                another base file is refused
# --compare FILE the record of the other size: the report adds each case's effect at both
#                sizes side by side
#
# Stop it at any time (Ctrl-C or kill: running cases write a checkpoint) and run the same
# command again: finished runs are skipped, an interrupted one continues with --restart.
# GB_BOUNDARY_BASE replaces the base file (a small stand-in for trying the script); GB_BUILD
# names the build folder (default build); GB_DIRECT_SHEAR names a direct_shear executable to
# use instead (nothing is then built).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
source "$GB_ROOT/scripts/stage.sh"
prog=boundary_study.sh
cases="rigid-fixed,rigid-free,rigid-spring,gypsum-fixed,photopolymer-fixed"
seeds="1,2,3"
size=quick
jobs=1
folder=""
record=""
compare=""
while [ $# -gt 0 ]; do
  case $1 in
    --cases) cases=${2:?"$prog: --cases needs a value"}; shift 2 ;;
    --seeds) seeds=${2:?"$prog: --seeds needs a value"}; shift 2 ;;
    --size) size=${2:?"$prog: --size needs a value"}; shift 2 ;;
    --jobs) jobs=${2:?"$prog: --jobs needs a value"}; shift 2 ;;
    --record) record=${2:?"$prog: --record needs a value"}; shift 2 ;;
    --compare) compare=${2:?"$prog: --compare needs a value"}; shift 2 ;;
    -h|--help) sed -n '2,33p' "${BASH_SOURCE[0]}"; exit 0 ;;
    -*) echo "$prog: unknown option '$1' (allowed: --cases, --seeds, --size, --jobs, --record, --compare)" >&2; exit 2 ;;
    *) folder=$1; shift ;;
  esac
done
# Every option is checked before anything is installed, built or written.
IFS=, read -ra case_list <<< "$cases"
[ ${#case_list[@]} -gt 0 ] || { echo "$prog: --cases: empty list" >&2; exit 2; }
for c in "${case_list[@]}"; do
  case $c in
    rigid-fixed|rigid-free|rigid-spring|gypsum-fixed|gypsum-free|gypsum-spring|photopolymer-fixed|photopolymer-free|\
photopolymer-spring|steel-fixed|steel-free|steel-spring) ;;
    *) echo "$prog: --cases: unknown case '$c' (allowed: MATERIAL-CAP, MATERIAL one of rigid, gypsum, photopolymer, steel; CAP one of fixed, free, spring)" >&2; exit 2 ;;
  esac
done
# The baseline prepares every seed's specimen: first in the list, once.
run_cases=(rigid-fixed)
for c in "${case_list[@]}"; do
  [[ " ${run_cases[*]} " == *" $c "* ]] || run_cases+=("$c")
done
gb_check_seeds "$prog" "$seeds"
case $size in quick|full) ;; *) echo "$prog: --size must be quick or full, got '$size'" >&2; exit 2 ;; esac
case $jobs in 1|2) ;; *) echo "$prog: --jobs must be 1 or 2, got '$jobs'" >&2; exit 2 ;; esac
if [ -n "$compare" ] && [ ! -f "$compare" ]; then
  echo "$prog: --compare: no such record '$compare'" >&2
  exit 2
fi
default_base=$GB_ROOT/scenarios/direct_shear/boundary_study.prm
[ "$size" = full ] && default_base=$GB_ROOT/scenarios/direct_shear/boundary_study_full.prm
base=${GB_BOUNDARY_BASE:-$default_base}
[ -f "$base" ] || { echo "$prog: base parameter file '$base' not found" >&2; exit 2; }
folder=$(realpath -m "${folder:-$GB_ROOT/runs/boundary_study_$size}")
record=$(realpath -m "${record:-$folder/cells.csv}")
# The record names its base by content (the files it includes too), so that runs of
# another specimen never mix in.
base_sum=$(sha256sum "$base" | cut -c1-16)
if [ -z "${GB_BOUNDARY_BASE:-}" ]; then
  for f in boundary_study.prm compliance_study.prm; do
    base_sum="$base_sum $(sha256sum "$GB_ROOT/scenarios/direct_shear/$f" | cut -c1-16)"
  done
fi
record_head="# boundary_study.sh runs; base $(basename "$base") sha256 $base_sum"
record_cols="case,size,seed,peak_kPa,e0,final_vertical_mm,dilation_mm,max_tilt_rad,wall_s,commit"
gb_check_record "$prog" "$record" "$record_head" runs
gb_stage_executable
GB_STAGE_FOLDER="$folder"
mkdir -p "$folder" "$(dirname "$record")"
[ -f "$record" ] || printf '%s\n%s\n' "$record_head" "$record_cols" > "$record"
commit=$(git -C "$GB_ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)

recorded() { awk -F, -v k="$1" '$1","$2","$3 == k { found = 1 } END { exit !found }' "$record"; }
# run_one CASE SEED: one run (the baseline prepares; the others shear its specimen).
run_one() {
  local c=$1 seed=$2
  local material=${c%-*} cap=${c#*-} name=$c-s$seed specimen=""
  if recorded "$c,$size,$seed"; then
    echo "== $name: recorded earlier in $record"
    return 0
  fi
  if [ "$c" != rigid-fixed ]; then
    specimen="$folder/rigid-fixed-s$seed/specimen.ckpt"
    [ -f "$specimen" ] || { echo "$prog: $name: no specimen $specimen (the baseline of seed $seed did not run here)" >&2; return 2; }
  fi
  local rc=0
  gb_stage "$name" "$base" "subsection Particles
  set seed = $seed
end
subsection Boundary
  set plate material = $material
end
subsection Cap
  set tilt = $cap
end
subsection Checkpoint
  set specimen = $specimen
end" || rc=$?
  # NAME.wall: the wall time of every call that worked on the run (gb_stage writes it).
  [ "$rc" -eq 0 ] || return "$rc"
  local summary wall
  summary=$(/usr/bin/python3 "$GB_ROOT/scripts/boundary_table.py" --summarise "$folder/$name/shear.csv") || return 2
  wall=$(awk '{ t += $1 } END { print t }' "$folder/$name.wall")
  (
    flock 9
    recorded "$c,$size,$seed" || echo "$c,$size,$seed,$summary,$wall,$commit" >> "$record"
  ) 9>> "$record"
  echo "== $name: recorded in $record"
}
# The runs as a pool of --jobs slots: every seed's baseline first, then the cases seed by
# seed; a case starts as soon as its baseline has written the specimen (specimen.ckpt, at the
# end of the consolidation, newer than the baseline's NAME.prm of this call) or has finished
# earlier, so that both slots stay busy with one seed too. After a run fails or stops, no
# other starts; the running ones finish and the first failure's exit status is returned.
tasks=()
for seed in "${seed_list[@]}"; do tasks+=("rigid-fixed:$seed"); done
for seed in "${seed_list[@]}"; do
  for c in "${run_cases[@]:1}"; do tasks+=("$c:$seed"); done
done
declare -A running=() launched=()
# ready TASK: the case may start now (its baseline's specimen is there, or it never will be
# from this call, and run_one says why).
ready() {
  local c=${1%:*} seed=${1#*:} b=rigid-fixed-s${1#*:}
  [ "$c" = rigid-fixed ] && return 0
  recorded "$c,$size,$seed" && return 0
  [ -f "$folder/$b.done" ] && return 0
  if [ -n "${launched[rigid-fixed:$seed]:-}" ]; then
    # The baseline runs (or ran) in this call: its specimen counts once written anew.
    [ -f "$folder/$b/specimen.ckpt" ] && [ "$folder/$b/specimen.ckpt" -nt "$folder/$b.prm" ] && return 0
    local pid
    for pid in "${!running[@]}"; do [ "${running[$pid]}" = "rigid-fixed:$seed" ] && return 1; done
    return 0
  fi
  local t
  for t in "${tasks[@]}"; do [ "$t" = "rigid-fixed:$seed" ] && return 1; done
  return 0
}
[ "$jobs" = 2 ] && export GB_STAGE_QUIET=1
echo "== $prog: ${#run_cases[@]} cases x seeds $seeds, size $size, in $folder, $jobs at a time"
rc=0
while :; do
  # Start what may start while a slot is free.
  while [ "$rc" -eq 0 ] && [ ${#running[@]} -lt "$jobs" ]; do
    next=-1
    for k in "${!tasks[@]}"; do
      if ready "${tasks[$k]}"; then next=$k; break; fi
    done
    [ "$next" -ge 0 ] || break
    task=${tasks[$next]}
    unset "tasks[$next]"
    tasks=("${tasks[@]}")
    launched[$task]=1
    run_one "${task%:*}" "${task#*:}" &
    running[$!]=$task
  done
  [ ${#running[@]} -gt 0 ] || break
  # Wait for a run to end, or (with a slot free and a case waiting for its specimen) poll.
  if [ "$rc" -eq 0 ] && [ ${#running[@]} -lt "$jobs" ] && [ ${#tasks[@]} -gt 0 ]; then
    sleep 0.25
    for pid in "${!running[@]}"; do
      kill -0 "$pid" 2>/dev/null && continue
      r=0
      wait "$pid" || r=$?
      unset "running[$pid]"
      [ "$r" -ne 0 ] && [ "$rc" -eq 0 ] && rc=$r
    done
  else
    r=0
    ended=""
    wait -n -p ended "${!running[@]}" || r=$?
    [ -n "$ended" ] && unset "running[$ended]"
    [ "$r" -ne 0 ] && [ "$rc" -eq 0 ] && rc=$r
  fi
done
[ "$rc" -eq 0 ] || exit "$rc"
extra=()
[ -n "$compare" ] && extra=(--compare "$compare")
/usr/bin/python3 "$GB_ROOT/scripts/boundary_table.py" "$record" --size "$size" --out "$folder/boundary_study.md" \
  --plot "$folder/boundary_study.png" "${extra[@]}"
echo "$prog: done; $folder/boundary_study.md, $folder/boundary_study.png"
