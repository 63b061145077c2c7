#!/usr/bin/env bash
# The boundary-plate study (Kittu, Tables 3.6 and 3.7): direct shear runs of steel balls with
# each boundary plate type on both the cap and the lower plate, at each normal stress, on
# several independent specimens (seeds), rigid boundaries. Each cell (plate, density, stress,
# seed) is one run with its own pour and consolidation at its stress, as each laboratory test
# had its own specimen. Writes FOLDER/<plate>-<stress>-<D|L>-s<seed>/ per run, then
# FOLDER/plate_study.md (peak with its seed scatter, phi' from the stresses, dilation at the
# end, each against its lab row; the plates' ranking and its rank correlation with the lab's)
# and FOLDER/plate_study.png.
#
#   scripts/plate_study.sh [--plates LIST] [--stresses LIST] [--seeds LIST] [--density D|L]
#                          [--size quick|full] [--jobs N] [--record FILE] [FOLDER]
#                          (default FOLDER: runs/plate_study, runs/plate_study_full with --size full)
#
# --plates LIST    comma-separated plate types among N, R1.5, R4.8, T1.5, T4.8, S, F
#                  (default: all seven)
# --stresses LIST  normal stresses in kPa, each in [1, 1000] (default: 50,100,150)
# --seeds LIST     specimen seeds, positive integers (default: 1,2,3)
# --density D|L    dense (default; preparation friction 0, Table 3.6) or loose (Table 3.7;
#                  the pour keeps the particle friction, scenarios/direct_shear/plate_study_loose.prm)
# --size S         quick (default: 2,000 spheres in the 26 mm box, plate_study.prm) or full
#                  (the laboratory's 63.5 mm box with 29,298 spheres, the same recipe,
#                  plate_study_full.prm; about 50 min a cell on one core)
# --jobs N         1 (default) or 2 runs at a time
# --record FILE    the cells' results, one CSV row per finished cell (default FOLDER/cells.csv):
#                  a cell with a row there is not run again, and the report is made from it.
#                  data/studies/plate_study_D.csv is the project's record of the dense grid
#                  (docs/studies.md); a record made with another base file is refused.
#
# The size is the base parameter file's: scenarios/direct_shear/plate_study.prm (the quick
# specimen, 2,000 spheres in the 26 mm box; docs/studies.md says why) or plate_study_full.prm
# (--size full). GB_PLATE_BASE replaces either (a small stand-in for trying the script). Stop it at any time (Ctrl-C or kill: running
# cells write a checkpoint) and run the same command again: finished cells are skipped, an
# interrupted one continues with --restart. GB_BUILD names the build folder (default build);
# GB_DIRECT_SHEAR names a direct_shear executable to use instead (nothing is then built).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
source "$GB_ROOT/scripts/stage.sh"
plates="N,R1.5,R4.8,T1.5,T4.8,S,F"
stresses="50,100,150"
seeds="1,2,3"
density=D
size=quick
jobs=1
folder=""
record=""
prog=plate_study.sh
while [ $# -gt 0 ]; do
  case $1 in
    --plates) plates=${2:?"$prog: --plates needs a value"}; shift 2 ;;
    --stresses) stresses=${2:?"$prog: --stresses needs a value"}; shift 2 ;;
    --seeds) seeds=${2:?"$prog: --seeds needs a value"}; shift 2 ;;
    --density) density=${2:?"$prog: --density needs a value"}; shift 2 ;;
    --size) size=${2:?"$prog: --size needs a value"}; shift 2 ;;
    --jobs) jobs=${2:?"$prog: --jobs needs a value"}; shift 2 ;;
    --record) record=${2:?"$prog: --record needs a value"}; shift 2 ;;
    -h|--help) sed -n '2,35p' "${BASH_SOURCE[0]}"; exit 0 ;;
    -*) echo "$prog: unknown option '$1' (allowed: --plates, --stresses, --seeds, --density, --size, --jobs, --record)" >&2; exit 2 ;;
    *) folder=$1; shift ;;
  esac
done
# Every option is checked before anything is installed, built or written.
IFS=, read -ra plate_list <<< "$plates"
for p in "${plate_list[@]}"; do
  case $p in N|R1.5|R4.8|T1.5|T4.8|S|F) ;;
    *) echo "$prog: --plates: unknown plate type '$p' (allowed: N, R1.5, R4.8, T1.5, T4.8, S, F)" >&2; exit 2 ;;
  esac
done
IFS=, read -ra stress_list <<< "$stresses"
[ ${#stress_list[@]} -gt 0 ] || { echo "$prog: --stresses: empty list" >&2; exit 2; }
for s in "${stress_list[@]}"; do
  if ! [[ $s =~ ^[0-9]+([.][0-9]+)?$ ]] || ! awk -v s="$s" 'BEGIN { exit !(s >= 1 && s <= 1000) }'; then
    echo "$prog: --stresses: '$s' is not a normal stress in kPa (a plain number in [1, 1000]; list: '$stresses')" >&2
    exit 2
  fi
done
gb_check_seeds "$prog" "$seeds"
case $density in D|L) ;; *) echo "$prog: --density must be D or L, got '$density'" >&2; exit 2 ;; esac
case $size in quick|full) ;; *) echo "$prog: --size must be quick or full, got '$size'" >&2; exit 2 ;; esac
case $jobs in 1|2) ;; *) echo "$prog: --jobs must be 1 or 2, got '$jobs'" >&2; exit 2 ;; esac
default_base=$GB_ROOT/scenarios/direct_shear/plate_study.prm
[ "$size" = full ] && default_base=$GB_ROOT/scenarios/direct_shear/plate_study_full.prm
base=${GB_PLATE_BASE:-$default_base}
[ -f "$base" ] || { echo "$prog: base parameter file '$base' not found" >&2; exit 2; }
default_folder=$GB_ROOT/runs/plate_study
[ "$size" = full ] && default_folder=$GB_ROOT/runs/plate_study_full
folder=$(realpath -m "${folder:-$default_folder}")
record=$(realpath -m "${record:-$folder/cells.csv}")
# The record names its base file by content, so that cells of another specimen never mix in.
base_sum=$(sha256sum "$base" | cut -c1-16)
# plate_study_full.prm includes plate_study.prm: both files make the specimen.
[ -z "${GB_PLATE_BASE:-}" ] && [ "$size" = full ] &&
  base_sum="$base_sum with $(sha256sum "$GB_ROOT/scenarios/direct_shear/plate_study.prm" | cut -c1-16)"
[ "$density" = L ] && base_sum="$base_sum loose $(sha256sum "$GB_ROOT/scenarios/direct_shear/plate_study_loose.prm" | cut -c1-16)"
record_head="# plate_study.sh cells; base $(basename "$base") sha256 $base_sum"
record_cols="plate,normal_stress_kPa,density,seed,peak_kPa,e0,final_vertical_mm,dilation_mm,wall_s,commit"
gb_check_record "$prog" "$record" "$record_head" cells
gb_stage_executable
GB_STAGE_FOLDER="$folder"
mkdir -p "$folder" "$(dirname "$record")"
[ -f "$record" ] || printf '%s\n%s\n' "$record_head" "$record_cols" > "$record"
commit=$(git -C "$GB_ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)

loose=""
[ "$density" = L ] && loose="include $GB_ROOT/scenarios/direct_shear/plate_study_loose.prm"
cells=()
for p in "${plate_list[@]}"; do
  for s in "${stress_list[@]}"; do
    for seed in "${seed_list[@]}"; do
      cells+=("$p|$s|$seed")
    done
  done
done
# recorded KEY: the record has a row for the cell KEY (plate,stress,density,seed).
recorded() { awk -F, -v k="$1" '$1","$2","$3","$4 == k { found = 1 } END { exit !found }' "$record"; }
# cell PLATE|STRESS|SEED: one run.
cell() {
  local p=${1%%|*} rest=${1#*|}
  local s=${rest%%|*} seed=${rest#*|}
  local pa name=$p-$s-$density-s$seed
  if recorded "$p,$s,$density,$seed"; then
    echo "== $name: recorded earlier in $record"
    return 0
  fi
  pa=$(awk -v s="$s" 'BEGIN { printf "%.10g", s * 1000 }')
  local rc=0
  gb_stage "$name" "$base" "$loose
subsection Plates
  set top = $p
  set bottom = $p
end
subsection Particles
  set seed = $seed
end
subsection Preparation
  set normal stress = $pa
end" || rc=$?
  # NAME.wall: the wall time of every call that worked on the cell (gb_stage writes it).
  [ "$rc" -eq 0 ] || return "$rc"
  local summary wall
  summary=$(/usr/bin/python3 "$GB_ROOT/scripts/plate_table.py" --summarise "$folder/$name/shear.csv") || return 2
  wall=$(awk '{ t += $1 } END { print t }' "$folder/$name.wall")
  # One row per cell, appended under a lock (two queues may finish at once).
  (
    flock 9
    recorded "$p,$s,$density,$seed" || echo "$p,$s,$density,$seed,$summary,$wall,$commit" >> "$record"
  ) 9>> "$record"
  echo "== $name: recorded in $record"
}
echo "== $prog: ${#cells[@]} runs (${plates} x ${stresses} kPa x seeds ${seeds}, density $density) in $folder"
if [ "$jobs" = 2 ]; then
  # Two queues, one core each; Ctrl-C reaches both (one process group).
  export GB_STAGE_QUIET=1
  ( for ((k = 0; k < ${#cells[@]}; k += 2)); do cell "${cells[$k]}" || exit $?; done ) &
  pid=$!
  rc_b=0
  for ((k = 1; k < ${#cells[@]}; k += 2)); do cell "${cells[$k]}" || { rc_b=$?; break; }; done
  rc_a=0
  wait "$pid" || rc_a=$?
  [ "$rc_a" -ne 0 ] && exit "$rc_a"
  [ "$rc_b" -ne 0 ] && exit "$rc_b"
else
  for c in "${cells[@]}"; do cell "$c" || exit $?; done
fi
/usr/bin/python3 "$GB_ROOT/scripts/plate_table.py" "$record" --density "$density" \
  --lab "$GB_ROOT/data/lab_tables.csv" --out "$folder/plate_study.md" --plot "$folder/plate_study.png"
echo "$prog: done; $folder/plate_study.md, $folder/plate_study.png"
