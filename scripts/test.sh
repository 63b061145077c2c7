#!/usr/bin/env bash
# Whole test suite: installs what is missing, builds (Release), runs every test with ctest,
# then rebuilds the DEM and analysis unit tests with AddressSanitizer +
# UndefinedBehaviorSanitizer and runs them again (skip that with GB_SANITIZE=0).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
gb_install_missing
gb_build "$GB_ROOT/build"
(cd "$GB_ROOT/build" && ctest --output-on-failure -j "$(nproc)")
# The blind check of the diagnosis prints its scores here (ctest shows a passing test's output
# only on request).
blind="$GB_ROOT/build/tests/work/diagnose_blind_small/blind.md"
if [ -f "$blind" ]; then
  echo "Blind check of the sim-to-real diagnosis (ctest diagnose.blind_small; table in $blind):"
  sed -n '/^top-1/,$p' "$blind"
fi
if [ "${GB_SANITIZE:-1}" != "0" ]; then
  san="$GB_ROOT/build-sanitize"
  if [ ! -f "$san/CMakeCache.txt" ]; then
    cmake -S "$GB_ROOT" -B "$san" -DCMAKE_BUILD_TYPE=Release -DGB_SANITIZE=ON -DGB_BUILD_BENCHMARKS=OFF \
      -DGB_NATIVE=OFF
  fi
  # Only the unit tests that run here: the FE and coupling code stays out of this build.
  cmake --build "$san" -j "$(nproc)" --target dem_tests analysis_tests
  (cd "$san" && ctest --output-on-failure -j "$(nproc)" -L dem)
fi
