#!/usr/bin/env bash
# The Chapter-4 reproduction at full size (docs/validation.md): the dense 29,298-sphere
# specimen with flat plates at 50 kPa, sheared 8 mm with boundary friction 0.0
# (chapter4_fric0.prm, which also prepares the specimen) and 10.0 (chapter4_fric10.prm on
# the same specimen), then the same specimen sheared at half the velocity (the full-size
# quasi-static check). Writes FOLDER/chapter4.png (both curves against the lab N-50-D range)
# and FOLDER/velocity_halving.png, and each run's peak against the lab row in FOLDER/*.log.
#
#   scripts/chapter4.sh [FOLDER]          (default: runs/chapter4)
#
# Many hours on one core (docs/validation.md gives the measured rates). Stop it at any time
# (Ctrl-C or kill: the running stage writes a checkpoint) and run the same command again: a
# finished stage is skipped and an interrupted one continues with --restart. Environment:
# GB_CH4_HALF=0 skips the half-velocity stage; GB_BUILD names the build folder (default build).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
folder=$(realpath -m "${1:-$GB_ROOT/runs/chapter4}")
build="$GB_ROOT/${GB_BUILD:-build}"
gb_install_missing
gb_build "$build" > /dev/null
ds="$build/scenarios/direct_shear/direct_shear"
mkdir -p "$folder"

# stage NAME BASE.prm [extra .prm text]: runs one stage unless FOLDER/NAME.done exists.
stage() {
  local name=$1 base=$2 extra=${3:-}
  [ -f "$folder/$name.done" ] && { echo "== $name: done earlier ($folder/$name.log)"; return 0; }
  cat > "$folder/$name.prm" <<EOF
include $GB_ROOT/scenarios/direct_shear/$base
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
  set +e
  "$ds" "${args[@]}" 2>&1 | tee -a "$folder/$name.log"
  local rc=${PIPESTATUS[0]}
  set -e
  if [ "$rc" -ne 0 ]; then
    echo "chapter4.sh: stage $name stopped with exit status $rc; run the command again to continue" >&2
    exit "$rc"
  fi
  touch "$folder/$name.done"
}

specimen="subsection Checkpoint
  set specimen = $folder/fric0/specimen.ckpt
end"
stage fric0 chapter4_fric0.prm
stage fric10 chapter4_fric10.prm "$specimen"
plot="$GB_ROOT/scripts/plot_shear.py"
/usr/bin/python3 "$plot" "$folder/fric0/shear.csv" "$folder/fric10/shear.csv" --labels "DEM Fric0.0,DEM Fric10.0" \
  --lab-range 20.6,24.1 --title "Chapter 4 at full size: N-50-D" --out "$folder/chapter4.png"
if [ "${GB_CH4_HALF:-1}" != "0" ]; then
  stage fric0_half chapter4_fric0.prm "$specimen
subsection Shear
  set velocity = 0.01
end"
  /usr/bin/python3 "$plot" "$folder/fric0/shear.csv" "$folder/fric0_half/shear.csv" --labels "0.02 m/s,0.01 m/s" \
    --lab-range 20.6,24.1 --title "Full size, Fric0.0: velocity halved" --out "$folder/velocity_halving.png"
fi
echo "chapter4.sh: done; plots in $folder, peaks against the lab row in $folder/*.log"
