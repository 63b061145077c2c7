#!/usr/bin/env bash
# Whole test suite: installs what is missing, builds (Release), runs every test with ctest,
# then
#  - the sanitizer stage: rebuilds the DEM (engine, io, lab) and analysis unit tests with
#    AddressSanitizer + UndefinedBehaviorSanitizer and runs them; GB_SANITIZE=full also
#    builds the FE and coupling unit tests and the direct_shear executable that way and runs
#    those tests and one short end-to-end direct shear run (tests/inputs/ds_restart.prm, cut
#    short) under them (its first build took more than 55 minutes on a loaded 2-core
#    machine; skip the stage with GB_SANITIZE=0);
#  - a short fuzz run of every file reader (tests/fuzz; libFuzzer with clang, installed when
#    missing, else a mutation loop under the sanitizers; GB_FUZZ_SECONDS per target, default
#    10; skip with GB_FUZZ=0).
# Each stage prints its wall time.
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
  t0=$(date +%s)
  san="$GB_ROOT/build-sanitize"
  if [ ! -f "$san/CMakeCache.txt" ]; then
    cmake -S "$GB_ROOT" -B "$san" -DCMAKE_BUILD_TYPE=Release -DGB_SANITIZE=ON -DGB_BUILD_BENCHMARKS=OFF \
      -DGB_NATIVE=OFF
  fi
  # Open MPI and PETSc keep allocations until exit by design: leak reports are off, every
  # other finding (bad access, use after free, undefined behaviour) fails the stage. Set
  # before the build, which lists the tests by running the binaries.
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=0:halt_on_error=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  if [ "${GB_SANITIZE:-1}" != "full" ]; then
    # Default: the DEM (engine, io, lab) and analysis unit tests.
    cmake --build "$san" -j "$(nproc)" --target dem_tests analysis_tests
    (cd "$san" && ctest --output-on-failure -j "$(nproc)" -L dem)
    echo "== sanitizer stage: $(( $(date +%s) - t0 )) s"
  else
  cmake --build "$san" -j "$(nproc)" --target dem_tests analysis_tests fem_tests coupling_tests direct_shear
  # Unit tests only (-LE scenario): the scenario tests run in the Release build above.
  (cd "$san" && ctest --output-on-failure -j "$(nproc)" -L "dem|fem|coupling" -LE scenario)
  # One short end-to-end run: the 320-sphere restart specimen, poured for 0.05 s,
  # consolidated, sheared 0.1 mm with a displacement profile at 0.05 mm (every phase and
  # output path once).
  work="$san/tests/work"
  mkdir -p "$work"
  cat >"$work/ds_sanitize.prm" <<PRM
include $GB_ROOT/tests/inputs/ds_restart.prm
subsection Preparation
  set settle time max = 0.05
end
subsection Shear
  set displacement = 0.0001
  set profiles at = 0.00005
end
subsection Output
  set folder = ds_sanitize_out
  set overwrite = true
end
PRM
  rm -rf "$work/ds_sanitize_out"
  (cd "$work" && "$san/scenarios/direct_shear/direct_shear" ds_sanitize.prm)
  echo "== sanitizer stage: $(( $(date +%s) - t0 )) s"
  fi
fi
if [ "${GB_FUZZ:-1}" != "0" ]; then
  t0=$(date +%s)
  fuzz="$GB_ROOT/build-fuzz"
  if ! { command -v clang++ >/dev/null && ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; }; then
    gb_install_missing "${GB_FUZZ_PACKAGES[@]}" || echo "== clang/libFuzzer not installable: fuzzing with the mutation loop"
  fi
  if [ ! -f "$fuzz/CMakeCache.txt" ]; then
    if command -v clang++ >/dev/null; then
      CC=clang CXX=clang++ cmake -S "$GB_ROOT" -B "$fuzz" -DCMAKE_BUILD_TYPE=Release -DGB_FUZZ=ON -DGB_BUILD_BENCHMARKS=OFF
    else
      cmake -S "$GB_ROOT" -B "$fuzz" -DCMAKE_BUILD_TYPE=Release -DGB_FUZZ=ON -DGB_BUILD_BENCHMARKS=OFF
    fi
  fi
  cmake --build "$fuzz" -j "$(nproc)" --target gb_fuzz
  bash "$GB_ROOT/tests/fuzz/run_fuzz.sh" "$fuzz" --time "${GB_FUZZ_SECONDS:-10}"
  echo "== fuzz stage: $(( $(date +%s) - t0 )) s"
fi
