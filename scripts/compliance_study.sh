#!/usr/bin/env bash
# Boundary-compliance study: prepares one quick specimen on rigid plates and shears it with
# rigid, steel (200 GPa), printed gypsum (2.9 GPa) and soft (0.5 GPa) plates, each with the
# cap tilt fixed and free (scenarios/direct_shear/compliance_study.prm). Writes the runs, a
# comparison table (compliance_table.md / .csv) and plots (compliance_curves.png) into a new
# folder (default output/compliance-study-<date-time>; an existing folder is refused).
#
#   bash scripts/compliance_study.sh [OUTPUT_FOLDER]
#   bash scripts/compliance_study.sh OUTPUT_FOLDER --resume   # run the cases not yet done
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
gb_install_missing
gb_build "$GB_ROOT/build"
out=${1:-$GB_ROOT/output/compliance-study-$(date +%Y%m%d-%H%M%S)}
resume=${2:-}
if [ -e "$out" ] && [ "$resume" != --resume ]; then
  echo "compliance_study.sh: error: '$out' exists; give a new folder (or add --resume)" >&2
  exit 2
fi
mkdir -p "$out"
out=$(cd "$out" && pwd)
bin="$GB_ROOT/build/scenarios/direct_shear/direct_shear"

# run_case NAME MATERIAL TILT [SPECIMEN] [E] [CONTACT_E CONTACT_NU]
# CONTACT_E / CONTACT_NU set the particle-plate contact material of a rigid plate (the
# contact alone, without the FE body).
run_case() {
  local name=$1 material=$2 tilt=$3 specimen=${4:-} modulus=${5:-0} contact_e=${6:-} contact_nu=${7:-}
  local nu=-2
  [ "$material" = custom ] && nu=0.35
  if [ -f "$out/$name.log" ] && grep -q "^direct_shear: done" "$out/$name.log"; then
    echo "== $name: done before"
    return 0
  fi
  rm -rf "${out:?}/$name"
  cat > "$out/$name.prm" <<PRM
include $GB_ROOT/scenarios/direct_shear/compliance_study.prm
subsection Boundary
  set plate material = $material
  set Young's modulus = $modulus
  set Poisson's ratio = $nu
end
subsection Cap
  set tilt = $tilt
end
subsection Checkpoint
  set specimen = $specimen
end
subsection Output
  set folder = $out/$name
end
PRM
  if [ -n "$contact_e" ]; then
    printf 'subsection Material plate\n  set Young'"'"'s modulus = %s\n  set Poisson'"'"'s ratio = %s\nend\n' \
      "$contact_e" "$contact_nu" >> "$out/$name.prm"
  fi
  echo "== $name: plate $material${modulus:+ (E = $modulus Pa)}, cap tilt $tilt"
  "$bin" "$out/$name.prm" > "$out/$name.log" 2>&1 || { echo "== $name failed: see $out/$name.log" >&2; return 1; }
  grep -E "^analysis: peak" "$out/$name.log" || true
}

start=$(date +%s)
run_case rigid_fixed rigid fixed || { echo "compliance_study.sh: the baseline failed" >&2; exit 1; }
spec="$out/rigid_fixed/specimen.ckpt"
# The other seven shear the same specimen, two at a time.
pids=()
for material in rigid steel gypsum soft; do
  for tilt in fixed free; do
    [ "$material/$tilt" = rigid/fixed ] && continue
    case $material in
      soft) run_case "${material}_${tilt}" custom "$tilt" "$spec" 5e8 || true & ;;
      *) run_case "${material}_${tilt}" "$material" "$tilt" "$spec" || true & ;;
    esac
    pids+=($!)
    if [ ${#pids[@]} -ge 2 ]; then wait "${pids[0]}" || true; pids=("${pids[@]:1}"); fi
  done
done
for p in "${pids[@]}"; do wait "$p" || true; done
# The gypsum contact stiffness on a rigid plate: separates the local (Hertz) part of the
# gypsum plates' effect from the FE body's.
run_case rigid_gypsum_contact_fixed rigid fixed "$spec" 0 2.9e9 0.27 || true
echo "== study wall time $(( $(date +%s) - start )) s"
args=()
for name in rigid_fixed rigid_free steel_fixed steel_free gypsum_fixed gypsum_free soft_fixed soft_free \
  rigid_gypsum_contact_fixed; do
  args+=("$name=$out/$name/shear.csv")
done
/usr/bin/python3 "$GB_ROOT/scripts/compliance_table.py" --out "$out" "${args[@]}"
echo "== table: $out/compliance_table.md, plots: $out/compliance_curves.png"
