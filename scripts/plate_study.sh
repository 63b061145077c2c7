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
#                          [--jobs N] [FOLDER]                  (default: runs/plate_study)
#
# --plates LIST    comma-separated plate types among N, R1.5, R4.8, T1.5, T4.8, S, F
#                  (default: all seven)
# --stresses LIST  normal stresses in kPa, each in [1, 1000] (default: 50,100,150)
# --seeds LIST     specimen seeds, positive integers (default: 1,2,3)
# --density D|L    dense (default; preparation friction 0, Table 3.6) or loose (Table 3.7;
#                  the pour keeps the particle friction, scenarios/direct_shear/plate_study_loose.prm)
# --jobs N         1 (default) or 2 runs at a time
#
# The size is the base parameter file's: scenarios/direct_shear/plate_study.prm (the quick
# specimen, 2,000 spheres in the 26 mm box; docs/studies.md says why). GB_PLATE_BASE replaces
# it (a small stand-in for trying the script). Stop it at any time (Ctrl-C or kill: running
# cells write a checkpoint) and run the same command again: finished cells are skipped, an
# interrupted one continues with --restart. GB_BUILD names the build folder (default build);
# GB_DIRECT_SHEAR names a direct_shear executable to use instead (nothing is then built).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
source "$GB_ROOT/scripts/stage.sh"
plates="N,R1.5,R4.8,T1.5,T4.8,S,F"
stresses="50,100,150"
seeds="1,2,3"
density=D
jobs=1
folder=""
prog=plate_study.sh
while [ $# -gt 0 ]; do
  case $1 in
    --plates) plates=${2:?"$prog: --plates needs a value"}; shift 2 ;;
    --stresses) stresses=${2:?"$prog: --stresses needs a value"}; shift 2 ;;
    --seeds) seeds=${2:?"$prog: --seeds needs a value"}; shift 2 ;;
    --density) density=${2:?"$prog: --density needs a value"}; shift 2 ;;
    --jobs) jobs=${2:?"$prog: --jobs needs a value"}; shift 2 ;;
    -h|--help) sed -n '2,28p' "${BASH_SOURCE[0]}"; exit 0 ;;
    -*) echo "$prog: unknown option '$1' (allowed: --plates, --stresses, --seeds, --density, --jobs)" >&2; exit 2 ;;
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
IFS=, read -ra seed_list <<< "$seeds"
[ ${#seed_list[@]} -gt 0 ] || { echo "$prog: --seeds: empty list" >&2; exit 2; }
for s in "${seed_list[@]}"; do
  [[ $s =~ ^[1-9][0-9]*$ ]] || { echo "$prog: --seeds: '$s' is not a positive integer (list: '$seeds')" >&2; exit 2; }
done
case $density in D|L) ;; *) echo "$prog: --density must be D or L, got '$density'" >&2; exit 2 ;; esac
case $jobs in 1|2) ;; *) echo "$prog: --jobs must be 1 or 2, got '$jobs'" >&2; exit 2 ;; esac
base=${GB_PLATE_BASE:-$GB_ROOT/scenarios/direct_shear/plate_study.prm}
[ -f "$base" ] || { echo "$prog: base parameter file '$base' not found" >&2; exit 2; }
folder=$(realpath -m "${folder:-$GB_ROOT/runs/plate_study}")
if [ -n "${GB_DIRECT_SHEAR:-}" ]; then
  GB_STAGE_DS=$GB_DIRECT_SHEAR  # a given executable (the tests): nothing installed or built
else
  build="$GB_ROOT/${GB_BUILD:-build}"
  gb_install_missing
  gb_build "$build" > /dev/null
  GB_STAGE_DS="$build/scenarios/direct_shear/direct_shear"
fi
GB_STAGE_FOLDER="$folder"
mkdir -p "$folder"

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
# cell PLATE|STRESS|SEED: one run.
cell() {
  local p=${1%%|*} rest=${1#*|}
  local s=${rest%%|*} seed=${rest#*|}
  local pa
  pa=$(awk -v s="$s" 'BEGIN { printf "%.10g", s * 1000 }')
  gb_stage "$p-$s-$density-s$seed" "$base" "$loose
subsection Plates
  set top = $p
  set bottom = $p
end
subsection Particles
  set seed = $seed
end
subsection Preparation
  set normal stress = $pa
end"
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
/usr/bin/python3 "$GB_ROOT/scripts/plate_table.py" "$folder" --density "$density" \
  --lab "$GB_ROOT/data/lab_tables.csv" --out "$folder/plate_study.md" --plot "$folder/plate_study.png"
echo "$prog: done; $folder/plate_study.md, $folder/plate_study.png"
