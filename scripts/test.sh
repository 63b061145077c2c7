#!/usr/bin/env bash
# Whole test suite: installs what is missing, builds (Release), runs every test with ctest,
# then
#  - the sanitizer stage: rebuilds the DEM (engine, io, lab), analysis, FE and coupling unit
#    tests and the direct_shear executable with AddressSanitizer + UndefinedBehaviorSanitizer
#    (-O1 -g1, GB_SANITIZE_FLAGS) and runs those tests and short end-to-end direct shear runs
#    (the soft restart specimen with the tilt and frame springs, stopped and restarted, and
#    sheared on compliant plates) under them, without five long physics tests that the Release
#    suite runs (docs/validation.md, Sanitizers); GB_SANITIZE=full runs those five too; skip
#    the stage with GB_SANITIZE=0;
#  - a short fuzz run of every file reader (tests/fuzz; libFuzzer with clang, installed when
#    missing, else a mutation loop under the sanitizers; GB_FUZZ_SECONDS per target, default
#    10; skip with GB_FUZZ=0).
# Each stage prints its wall time.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
gb_install_missing
gb_build "$GB_ROOT/build"
(cd "$GB_ROOT/build" && ctest --output-on-failure -j "$(nproc)")
# The small blind set of the diagnosis prints its scores here (ctest shows a passing test's
# output only on request).
blind="$GB_ROOT/build/tests/work/diagnose_blind_ensemble_small/blind.md"
if [ -f "$blind" ]; then
  echo "Blind check of the sim-to-real diagnosis (ctest diagnose.blind_ensemble_small; table in $blind):"
  sed -n '/^| case |/,$p' "$blind"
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
  # Five long physics tests, run in the Release suite, stay out of the default stage (about
  # 900 s of CPU under the sanitizers): the three frame-spring runs of lab/ (their checkpoint
  # test stays) and the two coupling runs whose code paths the shorter coupling tests and the
  # compliant end-to-end run below cover. GB_SANITIZE=full runs them as well.
  long='^(DirectShearFrame\.(UpperBoxMovesByShearForceOverStiffness|ServoHoldsNormalStressThroughFrameSpring|ZeroStiffnessIsTheRigidFrame)|Coupling\.(InterfaceEnergyBalanceOverLoadUnloadCycle|SphereOnBlockFollowsHertzPlusFeCompliance))$'
  [ "${GB_SANITIZE:-1}" = "full" ] && long='^$'
  # The DEM, analysis, FE and coupling unit tests and direct_shear, all at -O1 -g1
  # (GB_SANITIZE_FLAGS; only the project's sources are instrumented).
  cmake --build "$san" -j "$(nproc)" --target dem_tests analysis_tests fem_tests coupling_tests direct_shear
  echo "== sanitizer stage: build $(( $(date +%s) - t0 )) s"
  # Unit tests only: the scenario and bad-input tests, and the runs they need as fixtures
  # (the compliant restart chain among them), run in the Release build above.
  (cd "$san" && ctest --output-on-failure -j "$(nproc)" -L "dem|fem|coupling" -LE "scenario|bad_input" -E "$long")
  (
    # End to end: the soft restart specimen (tests/inputs/ds_restart_soft.prm, 320 spheres)
    # with the tilt spring and both frame springs, poured, consolidated and sheared 0.2 mm
    # with a displacement profile, stopped 1000 steps into the shear (checkpoint written)
    # and continued with --restart (checkpoint read, series cut back); then the FE plates:
    # the specimen prepared on compliant plates of the rigid material (the FE surface as a
    # rigid mesh, no FE solve) and sheared 0.05 mm on gypsum plates (about 800 FE solves,
    # load and displacement transfer) with a free cap, from that specimen.
    work="$san/tests/work"
    mkdir -p "$work"
    ds="$san/scenarios/direct_shear/direct_shear"
    cat >"$work/ds_sanitize.prm" <<PRM
include $GB_ROOT/tests/inputs/ds_restart_soft.prm
subsection Shear
  set displacement = 0.0002
  set profiles at = 0.0001
  set record interval = 5e-6
end
subsection Cap
  set tilt = spring
  set tilt stiffness = 2
  set tilt damping = 1e-3
  set mass = 0.005
  set frame stiffness = 1e6
end
subsection Box
  set ring lateral stiffness = 1e5
  set upper box mass = 0.05
end
subsection Output
  set folder = ds_sanitize_out
end
subsection Checkpoint
  set stop at step = shear+1000
end
PRM
    cat >"$work/ds_sanitize_compliant_rigid.prm" <<PRM
include $GB_ROOT/tests/inputs/ds_restart_soft.prm
subsection Shear
  set displacement = 0.00005
  set profiles at = 0.000025
end
subsection Boundary
  set model = compliant
  set plate material = rigid
  set thickness = 0.003
  set cell size = 0.0015
  set coupling interval = 5
end
subsection Cap
  set tilt = free
  set mass = 0.01
end
subsection Output
  set folder = ds_sanitize_compliant_rigid_out
end
PRM
    cat >"$work/ds_sanitize_compliant.prm" <<PRM
include ds_sanitize_compliant_rigid.prm
subsection Boundary
  set plate material = gypsum
end
subsection Output
  set folder = ds_sanitize_compliant_out
end
subsection Checkpoint
  set specimen = ds_sanitize_compliant_rigid_out/specimen.ckpt
end
PRM
    rm -rf "$work"/ds_sanitize_out "$work"/ds_sanitize_compliant_rigid_out "$work"/ds_sanitize_compliant_out
    t1=$(date +%s)
    rc=0
    (cd "$work" && "$ds" ds_sanitize.prm) || rc=$?
    if [ $rc -ne 4 ]; then
      echo "== sanitizer stage: direct_shear ds_sanitize.prm exited with $rc, not with the stop (4)"
      exit 1
    fi
    (cd "$work" && "$ds" ds_sanitize.prm --restart)
    (cd "$work" && "$ds" ds_sanitize_compliant_rigid.prm)
    (cd "$work" && "$ds" ds_sanitize_compliant.prm)
    echo "== sanitizer stage: end-to-end runs $(( $(date +%s) - t1 )) s"
  )
  echo "== sanitizer stage: $(( $(date +%s) - t0 )) s"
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
