#!/usr/bin/env bash
# Whole test suite: installs what is missing, builds (Release), runs every test with ctest,
# then rebuilds the unit tests with AddressSanitizer + UndefinedBehaviorSanitizer and runs
# them again (skip that with GB_SANITIZE=0).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
gb_install_missing
gb_build "$GB_ROOT/build"
(cd "$GB_ROOT/build" && ctest --output-on-failure -j "$(nproc)")
if [ "${GB_SANITIZE:-1}" != "0" ]; then
  gb_build "$GB_ROOT/build-sanitize" -DGB_SANITIZE=ON -DGB_BUILD_BENCHMARKS=OFF -DGB_NATIVE=OFF
  (cd "$GB_ROOT/build-sanitize" && ctest --output-on-failure -j "$(nproc)" -L dem)
fi
