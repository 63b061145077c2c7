#!/usr/bin/env bash
# Main job on the built-in default: installs what is missing, builds, and runs a quick pour
# of 2,000 steel spheres into the 63.5 mm cylinder. Output goes to a new folder
# output/demo-<date-time>/; open its scene.pvd in ParaView.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
gb_install_missing
gb_build "$GB_ROOT/build"
out="$GB_ROOT/output/demo-$(date +%Y%m%d-%H%M%S)"
cat > "$GB_ROOT/build/demo.prm" <<PRM
include $GB_ROOT/scenarios/settle/quick.prm
subsection Output
  set folder = $out
end
PRM
"$GB_ROOT/build/scenarios/settle/settle" "$GB_ROOT/build/demo.prm"
echo "== open $out/scene.pvd in ParaView (particles, contact forces and walls as one time series)"
