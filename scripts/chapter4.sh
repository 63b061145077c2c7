#!/usr/bin/env bash
# The Chapter-4 reproduction at full size (docs/validation.md): the dense 29,298-sphere
# specimen with flat plates at 50 kPa. One preparation (chapter4_fric0.prm: pour, reduced
# friction, layered spin, consolidation) writes FOLDER/prepare/specimen.ckpt; that one
# specimen is then sheared 8 mm with boundary friction 0.0 (fric0) and 10.0 (fric10,
# chapter4_fric10.prm), and with 0.0 at half the velocity (fric0_half, the quasi-static
# check). Writes FOLDER/chapter4.png (both curves against the lab N-50-D range),
# FOLDER/velocity_halving.png, FOLDER/specimen.png (void ratios of the measurement spheres and
# displacement profiles, cf. Figs. 4.5-4.8), FOLDER/force_network.png (contacts above the mean
# force in the mid slice at 0 and 6 mm, cf. Figs. 4.9-4.10), and each run's peak against the lab row in FOLDER/*.log.
#
#   scripts/chapter4.sh [--modulus-factor F] [--jobs N | --ranks N] [FOLDER]   (default: runs/chapter4)
#
# --modulus-factor F  multiplies the Young's modulus of the particles, the box and the plates
#                     (Table 4.2: G = 21 GPa) by F, 0 < F <= 1. The time step (0.2 x the
#                     Rayleigh step) grows as 1/sqrt(F), so F = 0.01 needs 10 x fewer steps;
#                     docs/validation.md gives what it changes. Default 1 (no scaling).
# --jobs N            1 (default) or 2: with 2, the half-velocity shear runs beside fric0 and
#                     fric10 once the specimen exists (one core each).
# --ranks N           each stage as one run on N MPI ranks (mpirun -np N), one stage after
#                     the other; N from 1 (default, serial) to the number of cores. Not with
#                     --jobs 2.
#
# Many hours on one core at F = 1 (docs/validation.md gives the measured rates). Stop it at
# any time (Ctrl-C or kill: the running stages write a checkpoint) and run the same command
# again: a finished stage is skipped and an interrupted one continues with --restart. A folder
# keeps the modulus factor it was started with; another factor needs another folder.
# Environment: GB_CH4_HALF=0 skips the half-velocity stage; GB_BUILD names the build folder
# (default build); GB_CH4_FRIC0 / GB_CH4_FRIC10 replace the two .prm files (a small stand-in
# for trying the script).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
source "$GB_ROOT/scripts/stage.sh"
factor=1
jobs=1
ranks=1
folder=""
while [ $# -gt 0 ]; do
  case $1 in
    --modulus-factor) factor=${2:?"chapter4.sh: --modulus-factor needs a value"}; shift 2 ;;
    --jobs) jobs=${2:?"chapter4.sh: --jobs needs a value"}; shift 2 ;;
    --ranks) ranks=${2:?"chapter4.sh: --ranks needs a value"}; shift 2 ;;
    -h|--help) sed -n '2,25p' "${BASH_SOURCE[0]}"; exit 0 ;;
    -*) echo "chapter4.sh: unknown option '$1' (allowed: --modulus-factor F, --jobs N, --ranks N)" >&2; exit 2 ;;
    *) folder=$1; shift ;;
  esac
done
if ! awk -v f="$factor" 'BEGIN { exit !(f + 0 > 0 && f + 0 <= 1 && f ~ /^[0-9.eE+-]+$/) }'; then
  echo "chapter4.sh: --modulus-factor must be a number in (0, 1], got '$factor'" >&2
  exit 2
fi
case $jobs in 1|2) ;; *) echo "chapter4.sh: --jobs must be 1 or 2, got '$jobs'" >&2; exit 2 ;; esac
cores=$(nproc)
if ! [[ $ranks =~ ^[1-9][0-9]*$ ]] || [ "$ranks" -gt "$cores" ]; then
  echo "chapter4.sh: --ranks must be a whole number from 1 to the $cores cores of this machine, got '$ranks'" >&2
  exit 2
fi
if [ "$ranks" -gt 1 ] && [ "$jobs" = 2 ]; then
  echo "chapter4.sh: --ranks $ranks and --jobs 2 together would need $((2 * ranks)) cores; choose one" >&2
  exit 2
fi
folder=$(realpath -m "${folder:-$GB_ROOT/runs/chapter4}")
fric0_prm=${GB_CH4_FRIC0:-$GB_ROOT/scenarios/direct_shear/chapter4_fric0.prm}
fric10_prm=${GB_CH4_FRIC10:-$GB_ROOT/scenarios/direct_shear/chapter4_fric10.prm}
build="$GB_ROOT/${GB_BUILD:-build}"
gb_install_missing
gb_build "$build" > /dev/null
ds="$build/scenarios/direct_shear/direct_shear"
mkdir -p "$folder"
if [ -f "$folder/modulus_factor" ]; then
  earlier=$(cat "$folder/modulus_factor")
  if ! awk -v a="$earlier" -v b="$factor" 'BEGIN { exit !(a + 0 == b + 0) }'; then
    echo "chapter4.sh: $folder was started with --modulus-factor $earlier, not $factor;" \
      "use another folder" >&2
    exit 2
  fi
else
  echo "$factor" > "$folder/modulus_factor"
fi

material=""
if awk -v f="$factor" 'BEGIN { exit !(f + 0 != 1) }'; then
  # Table 4.2's E = 2 G (1 + nu) = 5.46e10 Pa for particles, box and plates alike.
  modulus=$(awk -v f="$factor" 'BEGIN { printf "%.6g", 5.46e10 * f }')
  echo "== modulus factor $factor: Young's modulus $modulus Pa (particles, box, plates)"
  for m in particle box plate; do
    material+="subsection Material $m
  set Young's modulus = $modulus
end
"
  done
fi

# stage NAME BASE.prm [extra .prm text]: one resumable run (scripts/stage.sh) with the
# modulus scaling added.
GB_STAGE_DS=$ds
GB_STAGE_FOLDER=$folder
GB_STAGE_RANKS=$ranks
stage() { gb_stage "$1" "$2" "$material${3:-}"; }

# The preparation only: a shear displacement too short for the analysis ends the run right
# after specimen.ckpt is written.
stage prepare "$fric0_prm" "subsection Shear
  set displacement = 1e-6
end" || exit $?
specimen="subsection Checkpoint
  set specimen = $folder/prepare/specimen.ckpt
end"
half="$specimen
subsection Shear
  set velocity = 0.01
end"
want_half=${GB_CH4_HALF:-1}
if [ "$jobs" = 2 ] && [ "$want_half" != 0 ]; then
  # One core each: fric0 then fric10 beside fric0_half. Ctrl-C reaches both (one process
  # group); each writes its checkpoint.
  ( export GB_STAGE_QUIET=1; stage fric0 "$fric0_prm" "$specimen" && stage fric10 "$fric10_prm" "$specimen" ) &
  pid=$!
  rc_half=0
  GB_STAGE_QUIET=1 stage fric0_half "$fric0_prm" "$half" || rc_half=$?
  rc_pair=0
  wait "$pid" || rc_pair=$?
  [ "$rc_pair" -ne 0 ] && exit "$rc_pair"
  [ "$rc_half" -ne 0 ] && exit "$rc_half"
else
  stage fric0 "$fric0_prm" "$specimen" || exit $?
  stage fric10 "$fric10_prm" "$specimen" || exit $?
  if [ "$want_half" != 0 ]; then
    stage fric0_half "$fric0_prm" "$half" || exit $?
  fi
fi
plot="$GB_ROOT/scripts/plot_shear.py"
/usr/bin/python3 "$plot" "$folder/fric0/shear.csv" "$folder/fric10/shear.csv" --labels "DEM Fric0.0,DEM Fric10.0" \
  --lab-range 20.6,24.1 --title "Chapter 4 at full size: N-50-D" --out "$folder/chapter4.png"
/usr/bin/python3 "$GB_ROOT/scripts/plot_specimen.py" "$folder/fric0" "$folder/fric10" \
  --labels "DEM Fric0.0,DEM Fric10.0" --out "$folder/specimen.png"
/usr/bin/python3 "$GB_ROOT/scripts/plot_force_network.py" "$folder/fric0" "$folder/fric10" --at 0,6 \
  --labels "DEM Fric0.0,DEM Fric10.0" --out "$folder/force_network.png"
if [ "$want_half" != 0 ]; then
  /usr/bin/python3 "$plot" "$folder/fric0/shear.csv" "$folder/fric0_half/shear.csv" --labels "0.02 m/s,0.01 m/s" \
    --lab-range 20.6,24.1 --title "Full size, Fric0.0: velocity halved" --out "$folder/velocity_halving.png"
fi
echo "chapter4.sh: done; plots in $folder, peaks against the lab row in $folder/*.log"
