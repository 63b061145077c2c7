#!/usr/bin/env bash
# Cost of a coupled direct shear step (compliant FE plates) against a rigid-plate step, at
# full size: shears one prepared specimen a short distance with rigid plates and then with
# compliant printed-gypsum plates (both plates, 5 mm), back to back on the same machine, and
# prints the shear-stage rate of each and the ratio. Both kinds of run use the same wall mesh
# (the FE surface; Boundary/plate material = rigid for the rigid run), so the ratio is the
# price of the coupling itself. Results: docs/benchmarks.md.
#
#   scripts/coupled_cost.sh SPECIMEN.ckpt [INTERVAL ...]
#
# SPECIMEN.ckpt: a prepared full-size specimen whose plates are rigid plates on the same FE
# surface mesh (specimen.ckpt of a chapter4_fric0.prm run with Boundary/model = compliant,
# plate material = rigid and the cell size, layers and thickness below).
# INTERVAL: coupling intervals to measure (default: 10 25). Environment: GB_COST_DISP (shear
# displacement per run, m; default 4e-5, about 8,000 steps), GB_COST_CELL (FE cell size, m;
# default 0.003), GB_COST_LAYERS (cells through the thickness; default 2), GB_BUILD (build
# folder; default build), GB_RANKS (MPI ranks of every run; default 1, started without mpirun).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
specimen=$(realpath "${1:?usage: coupled_cost.sh SPECIMEN.ckpt [INTERVAL ...]}")
shift
intervals=("$@")
[ ${#intervals[@]} -gt 0 ] || intervals=(10 25)
ds="$root/${GB_BUILD:-build}/scenarios/direct_shear/direct_shear"
[ -x "$ds" ] || { echo "coupled_cost.sh: no $ds (build first)" >&2; exit 2; }
disp=${GB_COST_DISP:-4e-5}
cell=${GB_COST_CELL:-0.003}
layers=${GB_COST_LAYERS:-2}
ranks=${GB_RANKS:-1}
launch=()
if [ "$ranks" != 1 ]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
  launch=(mpirun -np "$ranks")
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# One run: name, extra .prm text. Prints the shear-stage wall time line of the run.
run_case() {
  local name=$1 extra=$2
  cat > "$work/$name.prm" <<EOF
include $root/scenarios/direct_shear/chapter4_fric0.prm
subsection Checkpoint
  set specimen = $specimen
  set interval minutes = 0
end
subsection Shear
  set displacement = $disp
  set frame interval = 1
  set profiles at =
end
subsection Output
  set folder = $work/$name
  set progress interval = 0
end
$extra
${GB_COST_EXTRA:-}
EOF
  "${launch[@]}" "$ds" "$work/$name.prm" > "$work/$name.log" 2>&1 || { echo "coupled_cost.sh: $name failed:" >&2; tail -3 "$work/$name.log" >&2; exit 1; }
  local rate
  rate=$(sed -n 's/.*shear [0-9.]* s ([0-9]* steps, \([0-9]*\) steps\/s).*/\1/p' "$work/$name.log")
  [ -n "$rate" ] || { echo "coupled_cost.sh: $name: no shear timing in the log" >&2; exit 1; }
  echo "$rate"
}

echo "specimen $specimen, shear $disp m per run, FE cells $cell m x $layers layers, $ranks rank(s), $(nproc) cores"
boundary() {  # plate material, coupling interval
  printf 'subsection Boundary\n  set model = compliant\n  set plate material = %s\n  set thickness = 0.005\n  set cell size = %s\n  set layers = %s\n  set coupling interval = %s\nend\n' \
    "$1" "$cell" "$layers" "$2"
}
rigid=$(run_case rigid "$(boundary rigid 10)")
echo "rigid plates (same mesh): $rigid steps/s"
for k in "${intervals[@]}"; do
  compliant=$(run_case "compliant_$k" "$(boundary gypsum "$k")")
  solves=$(grep -o 'compliant plates: .*' "$work/compliant_$k.log" | head -1)
  awk -v r="$rigid" -v c="$compliant" -v k="$k" -v s="$solves" \
    'BEGIN { printf "compliant gypsum plates, interval %s: %s steps/s, cost ratio %.2f (%s)\n", k, c, r / c, s }'
  # The plates' response over the shear (means of shear.csv's rows): what a change of the FE
  # mesh (GB_COST_CELL) changes in the coupled result.
  awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
    { n++; e += $col["plate_strain_energy_J"]; b += $col["bottom_plate_deflection_um"]
      t += $col["cap_plate_deflection_um"]; if ($col["plate_max_displacement_um"] > m) m = $col["plate_max_displacement_um"]
      s += $col["shear_stress_kPa"] }
    END { printf "  over %d rows: strain energy %.4e J, deflection bottom %.5f um, cap %.5f um, largest plate displacement %.5f um, shear stress %.3f kPa\n",
          n, e / n, b / n, t / n, m, s / n }' "$work/compliant_$k/shear.csv"
done
grep -h "plate: .* DoFs" "$work"/compliant_*.log | sort -u
