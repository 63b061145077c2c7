include(GoogleTest)

# One binary for the DEM core; each test_*.cc adds its suites.
file(GLOB DEM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dem/test_*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/io/test_*.cc ${CMAKE_CURRENT_SOURCE_DIR}/lab/test_*.cc)
add_executable(dem_tests ${DEM_TEST_SOURCES})
target_compile_options(dem_tests PRIVATE ${GB_WARNINGS} -O2)
target_link_libraries(dem_tests PRIVATE lab io_parameters GTest::gtest GTest::gtest_main
                                        ${VTK_LIBRARIES})
target_compile_definitions(dem_tests PRIVATE
  GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" GB_BINARY_DIR="${PROJECT_BINARY_DIR}")
gtest_discover_tests(dem_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dem)

# One binary for the analysis library.
file(GLOB ANALYSIS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/test_*.cc)
if(ANALYSIS_TEST_SOURCES AND TARGET analysis)
  add_executable(analysis_tests ${ANALYSIS_TEST_SOURCES})
  target_compile_options(analysis_tests PRIVATE ${GB_WARNINGS})
  target_link_libraries(analysis_tests PRIVATE analysis GTest::gtest GTest::gtest_main)
  target_compile_definitions(analysis_tests PRIVATE GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(analysis_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "analysis;dem")
endif()

# Loads .pvd series with VTK's XML readers (used by the end-to-end tests).
add_executable(check_vtk_series tools/check_vtk_series.cc)
target_link_libraries(check_vtk_series PRIVATE ${VTK_LIBRARIES})

set(GB_TEST_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
file(MAKE_DIRECTORY ${GB_TEST_WORK})

# The rooms include only what they may: dem/ no file format, apparatus or deal.II; coupling/
# not the direct shear procedure (docs/architecture.md).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME architecture.rooms
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_rooms.py ${PROJECT_SOURCE_DIR})
# cmake --install into a fresh prefix; the example scenario of docs/example_scenario builds
# against the installed package (find_package) and runs.
add_test(NAME architecture.install_and_example
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_install.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${GB_TEST_WORK}/install_check)
set_tests_properties(architecture.install_and_example PROPERTIES LABELS scenario TIMEOUT 600)

# End-to-end: the settle executable runs and leaves series that VTK loads. The folder of an
# earlier test run is removed first (the input does not set overwrite).
add_test(NAME settle.runs
         COMMAND sh -c "rm -rf settle_smoke_out && \"$0\" \"$1\"" $<TARGET_FILE:settle>
                 ${CMAKE_CURRENT_SOURCE_DIR}/inputs/settle_smoke.prm
         WORKING_DIRECTORY ${GB_TEST_WORK})
set_tests_properties(settle.runs PROPERTIES FIXTURES_SETUP settle_output LABELS scenario)
foreach(series scene particles contacts walls)
  add_test(NAME settle.vtk_loads.${series}
           COMMAND check_vtk_series ${GB_TEST_WORK}/settle_smoke_out/${series}.pvd 4)
  set_tests_properties(settle.vtk_loads.${series} PROPERTIES FIXTURES_REQUIRED settle_output LABELS scenario)
endforeach()

# Bad input: a one-line error naming the file and the entry or line, non-zero exit, and
# nothing run or written.
set(GB_IN ${CMAKE_CURRENT_SOURCE_DIR}/inputs)
set(GB_EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/expect_error.sh)
function(gb_bad_input name regex)
  add_test(NAME bad_input.${name} COMMAND ${GB_EXPECT} ${regex} ${ARGN}
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(bad_input.${name} PROPERTIES LABELS bad_input)
endfunction()
gb_bad_input(unknown_prm_entry "[Ll]ine <3> of file <.*unknown_entry\\.prm>.*time stpe"
             --no-folder output -- $<TARGET_FILE:settle> ${GB_IN}/unknown_entry.prm)
gb_bad_input(value_out_of_range "[Ll]ine <3> of file <.*out_of_range\\.prm>.*2\\.5.*safety factor.*Double 1e-06\\.\\.\\.1"
             --no-folder output -- $<TARGET_FILE:settle> ${GB_IN}/out_of_range.prm)
gb_bad_input(time_step_above_rayleigh "Time/time step = 1e-05 s exceeds the Rayleigh time step"
             --no-folder dt_too_large_out -- $<TARGET_FILE:settle> ${GB_IN}/dt_too_large.prm)
gb_bad_input(missing_stl "does_not_exist\\.stl: cannot open STL file"
             --no-folder missing_stl_out -- $<TARGET_FILE:settle> ${GB_IN}/missing_stl.prm)
gb_bad_input(malformed_stl "malformed\\.stl: line 6: expected 'vertex', found 'vertx'"
             --no-folder malformed_stl_out -- $<TARGET_FILE:settle> ${GB_IN}/malformed_stl.prm)
gb_bad_input(truncated_stl "truncated\\.stl: truncated binary STL: header says 12 triangles, file holds 7"
             --no-folder truncated_stl_out -- $<TARGET_FILE:settle> ${GB_IN}/truncated_stl.prm)
if(GB_BUILD_BENCHMARKS)
  gb_bad_input(data_atom_count "bad_count\\.data.*header declares 3 atoms but the Atoms section holds 2 lines"
               -- $<TARGET_FILE:dem_benchmark> --data ${GB_IN}/bad_count.data)
endif()

add_executable(check_csv_band tools/check_csv_band.cc)
# One ctest <prefix>.<name> per band "name column statistic lo hi" (check_csv_band: the
# statistic of the column of a run's CSV lies in [lo, hi]), each needing the run's fixture.
function(gb_csv_bands prefix csv fixture)
  foreach(band ${ARGN})
    string(REPLACE " " ";" b "${band}")
    list(GET b 0 name)
    list(GET b 1 column)
    list(GET b 2 stat)
    list(GET b 3 lo)
    list(GET b 4 hi)
    add_test(NAME ${prefix}.${name} COMMAND check_csv_band ${csv} ${column} ${stat} ${lo} ${hi})
    set_tests_properties(${prefix}.${name} PROPERTIES FIXTURES_REQUIRED ${fixture} LABELS scenario)
  endforeach()
endfunction()

# More bad input, each refused before anything runs with one line naming the file, the entry
# or line, the value and the allowed range, and exit status 2 (docs/user_guide.md).
set(ST $<TARGET_FILE:settle>)
gb_bad_input(poisson_half "Line <3> of file <.*poisson_half\\.prm>.*value 0\\.5 for the entry named Poisson's ratio.*Double -0\\.99 <= x < 0\\.5"
             --exit 2 --no-folder poisson_half_out -- ${ST} ${GB_IN}/poisson_half.prm)
gb_bad_input(empty_prm "empty\\.prm: the parameter file sets no entry.*refusing to run on the built-in defaults"
             --exit 2 --no-folder output -- ${ST} ${GB_IN}/empty.prm)
# A NUL byte (found by fuzz_prm: it passed deal.II's pattern and failed its conversion).
gb_bad_input(nul_byte_prm "nul_byte\\.prm: line 2: a NUL byte: a parameter file must be text"
             --exit 2 --no-folder output -- ${ST} ${GB_IN}/nul_byte.prm)
# A '{' in a value (found by fuzz_prm: deal.II skips the pattern check of such a value).
gb_bad_input(brace_in_value_prm "brace_value\\.prm: line 3: '\\{' in a value: braces are not part of the parameter syntax"
             --exit 2 --no-folder output -- ${ST} ${GB_IN}/brace_value.prm)
gb_bad_input(comments_only_prm "comments_only\\.prm: the parameter file sets no entry"
             --exit 2 --no-folder output -- ${ST} ${GB_IN}/comments_only.prm)
gb_bad_input(include_relative_nested "Time/time step = 1e-05 s exceeds the Rayleigh time step"
             --exit 2 --no-folder include_nested_out -- ${ST} ${GB_IN}/include_nested.prm)
gb_bad_input(include_error_names_included_file "Line <2> of file <.*nested/bad_line\\.prm>.*safety factr"
             --exit 2 --no-folder include_bad_out -- ${ST} ${GB_IN}/include_bad_line.prm)
gb_bad_input(stl_zero_area_triangle "zero_area\\.stl: triangle 3 \\(facet on line 16\\) has zero area"
             --exit 2 --no-folder zero_area_out -- ${ST} ${GB_IN}/zero_area_stl.prm)
gb_bad_input(stl_huge_coordinate "huge_coordinate\\.stl: triangle 3 .*vertex coordinate 1e\\+308 m .*is absurd. allowed: \\[-10000, 10000\\] m"
             --exit 2 --no-folder huge_coordinate_out -- ${ST} ${GB_IN}/huge_coordinate_stl.prm)
if(GB_BUILD_BENCHMARKS)
  set(BM $<TARGET_FILE:dem_benchmark>)
  gb_bad_input(data_overlap "overlap\\.data: atom 5 \\(line 16\\) and atom 6 \\(line 17\\) overlap by 0\\.0002 m = 20 % of the smaller radius. allowed: up to 5 %"
               --exit 2 -- ${BM} --data ${GB_IN}/overlap.data)
  gb_bad_input(data_coinciding "coincide\\.data: atom 5 \\(line 16\\) and atom 6 \\(line 17\\) coincide"
               --exit 2 -- ${BM} --data ${GB_IN}/coincide.data --max-overlap 1)
  gb_bad_input(data_huge_sphere "huge_sphere\\.data: line 16: diameter 4\\.3e9 m of atom 5 is absurd. allowed: \\(0, 10\\] m"
               --exit 2 -- ${BM} --data ${GB_IN}/huge_sphere.data)
  gb_bad_input(data_huge_coordinate "huge_coordinate\\.data: line 16: coordinate x = 1e308 m of atom 5 is absurd"
               --exit 2 -- ${BM} --data ${GB_IN}/huge_coordinate.data)
  gb_bad_input(benchmark_max_overlap "--max-overlap = '2': allowed: a fraction of the smaller radius in \\[0, 1\\]"
               --exit 2 -- ${BM} --data ${GB_IN}/overlap.data --max-overlap 2)
  # Soft grains: the same overlap is accepted when allowed.
  add_test(NAME bad_input.data_overlap_allowed
           COMMAND ${BM} --data ${GB_IN}/overlap.data --max-overlap 0.25 --steps 10 --warmup 0)
  set_tests_properties(bad_input.data_overlap_allowed PROPERTIES LABELS bad_input)
endif()
if(TARGET direct_shear)
  set(DS $<TARGET_FILE:direct_shear>)
  gb_bad_input(ds_plate_poisson_half "Line <4> of file <.*ds_plate_poisson_half\\.prm>.*value 0\\.5 for the entry named Poisson's ratio.*< 0\\.5"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_plate_poisson_half.prm)
  gb_bad_input(ds_box_below_5_dmax "ds_box_too_small\\.prm: Box/diameter = 9 mm is below 5 x the largest of Particles/diameters \\(1\\.98 mm\\). allowed: >= 9\\.9 mm"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_box_too_small.prm)
  gb_bad_input(ds_sawtooth_too_tall "ds_sawtooth_too_tall\\.prm: Plates/sawtooth height = 1\\.5 mm of the bottom plate \\(S\\) reaches the shear plane.*allowed: < 1 mm"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_sawtooth_too_tall.prm)
  gb_bad_input(ds_rib_too_tall "ds_rib_too_tall\\.prm: Plates/rib height T = 4 mm of the bottom plate \\(T1\\.5\\) reaches the shear plane.*allowed: < 3\\.5 mm"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_rib_too_tall.prm)
  gb_bad_input(ds_empty_prm "empty\\.prm: the parameter file sets no entry"
               --exit 2 --no-folder output -- ${DS} ${GB_IN}/empty.prm)
  gb_bad_input(ds_profiles_not_a_number "ds_profiles_abc\\.prm: Shear/profiles at = 'abc': item 1 'abc' is not a number"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_profiles_abc.prm)
  gb_bad_input(ds_profiles_unit_suffix "ds_profiles_unit\\.prm: Shear/profiles at = '0\\.25mm': item 1 '0\\.25mm' is not a number \\(no unit suffix: the value is in m\\)"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_profiles_unit.prm)
  gb_bad_input(ds_normal_stresses_not_a_number "ds_stresses_abc\\.prm: Analysis/normal stresses = '50000, abc': item 2 'abc' is not a number"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_stresses_abc.prm)
  gb_bad_input(ds_bad_gmsh_file "ds_bad_mesh\\.prm: plate mesh file '.*bad_mesh\\.msh' does not load as a Gmsh volume mesh"
               --exit 2 --no-folder ds_bad_out -- ${DS} ${GB_IN}/ds_bad_mesh.prm)
  gb_bad_input(ds_unknown_option "direct_shear: error: unknown option '--restrat'"
               --exit 2 -- ${DS} ${GB_IN}/ds_restart.prm --restrat)
endif()
if(TARGET characterize)
  gb_bad_input(char_empty_prm "empty\\.prm: the parameter file sets no entry"
               --exit 2 --no-folder output -- $<TARGET_FILE:characterize> ${GB_IN}/empty.prm)
  gb_bad_input(char_unknown_option "characterize: error: unknown option '--bogus'"
               --exit 2 -- $<TARGET_FILE:characterize> --bogus)
endif()

# Fuzz targets of the readers (tests/fuzz; a separate build folder, scripts/test.sh runs them).
option(GB_FUZZ "Build the fuzz targets of the file readers (libFuzzer with clang)" OFF)
if(GB_FUZZ)
  add_subdirectory(fuzz)
endif()

# Bad input of direct_shear: one-line error naming the parameter, nothing written.
if(TARGET direct_shear)
  set(DS $<TARGET_FILE:direct_shear>)
  gb_bad_input(ds_unknown_plate "plate type 'Q7' is unknown. allowed: N, R1.5, R4.8, T1.5, T4.8, S, F, STL"
               --no-folder ds_unknown_plate_out -- ${DS} ${GB_IN}/ds_unknown_plate.prm)
  gb_bad_input(ds_plate_too_wide "plate STL '.*wide_plate.stl' is 30 mm wide. the box diameter is 20 mm"
               --no-folder ds_plate_too_wide_out -- ${DS} ${GB_IN}/ds_plate_too_wide.prm)
  gb_bad_input(ds_too_many_particles "Particles/number = 50000 does not fit the cloud cylinder"
               --no-folder ds_too_many_out -- ${DS} ${GB_IN}/ds_too_many.prm)
  gb_bad_input(ds_negative_velocity "Shear/velocity = -0.01.* is not allowed"
               --no-folder ds_negative_velocity_out -- ${DS} ${GB_IN}/ds_negative_velocity.prm)
  gb_bad_input(ds_missing_specimen "Checkpoint/specimen = '.*no_such_specimen.ckpt': no such file"
               --no-folder ds_missing_specimen_out -- ${DS} ${GB_IN}/ds_missing_specimen.prm)
  gb_bad_input(ds_target_void_ratio_too_low "Preparation/target void ratio = 0.300000 is below the random close packing"
               --no-folder ds_target_too_dense_out -- ${DS} ${GB_IN}/ds_target_too_dense.prm)
  gb_bad_input(ds_restart_without_checkpoint "--restart: no checkpoint '.*checkpoint.ckpt'"
               -- ${DS} ${GB_IN}/ds_negative_velocity.prm --restart)
  gb_bad_input(ds_negative_lateral_stiffness "Box/ring lateral stiffness = -100000 N/m is not allowed: it must be >= 0"
               --no-folder ds_negative_lateral_stiffness_out -- ${DS} ${GB_IN}/ds_negative_lateral_stiffness.prm)
  # scripts/chapter4.sh checks its options before it installs, builds or writes anything.
  gb_bad_input(chapter4_modulus_factor "--modulus-factor must be a number in \\(0, 1\\], got '2'"
               --no-folder ch4_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/chapter4.sh --modulus-factor 2 ch4_bad_out)
  gb_bad_input(chapter4_jobs "--jobs must be 1 or 2, got '3'"
               --no-folder ch4_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/chapter4.sh --jobs 3 ch4_bad_out)
  gb_bad_input(chapter4_ranks "--ranks must be a whole number from 1 to the [0-9]+ cores of this machine, got '0'"
               --no-folder ch4_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/chapter4.sh --ranks 0 ch4_bad_out)
  # scripts/render_frame.py names a missing run folder and a folder without scene.pvd (before
  # it needs VTK's Python module or a display).
  gb_bad_input(render_frame_no_folder "render_frame.py: error: no_such_run: no such folder"
               --exit 2 -- ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/render_frame.py no_such_run --out x.png)
  gb_bad_input(render_frame_no_scene "render_frame.py: error: .*inputs/scene.pvd: no such file"
               --exit 2 -- ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/render_frame.py ${GB_IN} --out x.png)
  # scripts/plate_study.sh checks its options before it installs, builds or writes anything,
  # and resumes after an interruption (on a small stand-in base).
  gb_bad_input(plate_study_unknown_plate "--plates: unknown plate type 'R2' \\(allowed: N, R1\\.5, R4\\.8, T1\\.5, T4\\.8, S, F\\)"
               --no-folder plate_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/plate_study.sh --plates N,R2 plate_bad_out)
  gb_bad_input(plate_study_stress_list "--stresses: '100kPa' is not a normal stress in kPa"
               --no-folder plate_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/plate_study.sh --stresses 50,100kPa plate_bad_out)
  gb_bad_input(plate_study_empty_stress "--stresses: '' is not a normal stress in kPa"
               --no-folder plate_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/plate_study.sh --stresses 50,,150 plate_bad_out)
  gb_bad_input(plate_study_size "--size must be quick or full, got 'huge'"
               --no-folder plate_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/plate_study.sh --size huge plate_bad_out)
  # scripts/boundary_study.sh checks its options before it installs, builds or writes anything,
  # and resumes after an interruption (a 200-sphere stand-in on FE-surface plates, about 30 s).
  gb_bad_input(boundary_study_unknown_case "--cases: unknown case 'wood-free' \\(allowed: MATERIAL-CAP"
               --no-folder boundary_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/boundary_study.sh --cases rigid-free,wood-free boundary_bad_out)
  gb_bad_input(boundary_study_seed_list "--seeds: '2x' is not a positive integer"
               --no-folder boundary_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/boundary_study.sh --seeds 1,2x boundary_bad_out)
  gb_bad_input(boundary_study_size "--size must be quick or full, got 'huge'"
               --no-folder boundary_bad_out -- bash ${PROJECT_SOURCE_DIR}/scripts/boundary_study.sh --size huge boundary_bad_out)
  add_test(NAME boundary_study.resumes
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_boundary_study_resume.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:direct_shear> ${GB_TEST_WORK}/boundary_study_resume)
  set_tests_properties(boundary_study.resumes PROPERTIES LABELS scenario TIMEOUT 900)
  add_test(NAME boundary_study.resumes.jobs2
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_boundary_study_resume.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:direct_shear> ${GB_TEST_WORK}/boundary_study_resume_jobs2 2)
  set_tests_properties(boundary_study.resumes.jobs2 PROPERTIES LABELS scenario TIMEOUT 900)
  # plate_table.py --compare: a record against itself differs by nothing, cell by cell (the
  # N-50 row of the shipped dense record: 28.39 +- 0.28 kPa over 3 seeds on both sides).
  add_test(NAME plate_table.compare
           COMMAND sh -c "${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/plate_table.py ${PROJECT_SOURCE_DIR}/data/studies/plate_study_D.csv --density D --lab ${PROJECT_SOURCE_DIR}/data/lab_tables.csv --out plate_compare.md --compare ${PROJECT_SOURCE_DIR}/data/studies/plate_study_D.csv --label a --compare-label b && grep -q '^| N | 50 | 3 / 3 | 28.39 +- 0.28 | 28.39 +- 0.28 | +0.00 | +0.00 | 0.683 / 0.683 |' plate_compare.md"
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(plate_table.compare PROPERTIES LABELS scenario TIMEOUT 120)
  # ensemble_shifts.py on the shipped blind-size store: the paired shift of the peak at the top
  # of the particle-friction prior (0.3 against the baseline's 0.0963, 6 seeds at 50 kPa) is the
  # one docs/diagnosis.md gives, +10.85 +- 0.97 kPa = 3.48 seed sd.
  add_test(NAME ensemble_shifts.blind_store
           COMMAND sh -c "${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/ensemble_shifts.py --library ${PROJECT_SOURCE_DIR}/scenarios/diagnose/effects_blind_study.lib --stress 50 ${PROJECT_SOURCE_DIR}/data/diagnosis_store/blind_tiny.csv.gz | grep -q '^| particle_friction | 0.3 | 6 | +10.85 +- 0.97 | +3.48 |'")
  set_tests_properties(ensemble_shifts.blind_store PROPERTIES LABELS scenario TIMEOUT 120)
  # diagnose_blind_study.py score on the recorded second blind study (data/diagnosis_study_2):
  # the scores docs/diagnosis.md gives, and what the counts can show (a calibrated 90 % interval
  # covers 9 or fewer of 12 with probability 0.11; an unbiased shrink prediction with the
  # recorded standard errors lands within +-15 % in 9.4 of 17 on average).
  add_test(NAME diagnose_blind_study.score
           COMMAND sh -c "out=$(${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/diagnose_blind_study.py score ${PROJECT_SOURCE_DIR}/scenarios/diagnose/blind_ensemble_study.prm --folder ${PROJECT_SOURCE_DIR}/data/diagnosis_study_2) && echo \"$out\" && echo \"$out\" | grep -q '^detectable single-effect cases named: 12 / 14 = 85.7 %' && echo \"$out\" | grep -q '^false attributions on no-effect cases: 2 / 60 = 3.3 %' && echo \"$out\" | grep -q 'covers 9 or fewer of 12 with probability 0.11$' && echo \"$out\" | grep -q 'lands within +-15 % in 9.4 of 17 on average (55 %)$'")
  set_tests_properties(diagnose_blind_study.score PROPERTIES LABELS scenario TIMEOUT 120)
  add_test(NAME plate_study.resumes
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_plate_study_resume.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:direct_shear> ${GB_TEST_WORK}/plate_study_resume)
  set_tests_properties(plate_study.resumes PROPERTIES LABELS scenario TIMEOUT 900)
  gb_bad_input(ds_frame_too_stiff "Cap/frame stiffness = 1e.20 N/m .*the time step .* s must be below 2/omega"
               --no-folder ds_frame_too_stiff_out -- ${DS} ${GB_IN}/ds_frame_too_stiff.prm)
  # A specimen from a LAMMPS data file (Specimen/data file): spheres reaching into a wall beyond
  # the allowed fraction of their radius, a malformed or missing file, Particles entries that a
  # data file would leave unused, an offset that is not three numbers; Box/ring segments' range.
  gb_bad_input(ds_data_wall_overlap "ds_data_wall_overlap\\.prm: Specimen/data file: .*ds_wall_overlap\\.data: atom 3 overlaps the wall lower_ring by 0\\.49.* mm = 49\\.5.* % of its radius. allowed: up to 5 % \\(Specimen/max overlap fraction. positions moved by Specimen/offset = 0, 0, 0 m\\)"
               --exit 2 --no-folder ds_data_wall_overlap_out -- ${DS} ${GB_IN}/ds_data_wall_overlap.prm)
  gb_bad_input(ds_data_plate_overlap "ds_plate_overlap\\.data: atom 2 overlaps the bottom plate \\(Plates/bottom = N\\) by 0\\.19 mm = 19\\.19.* % of its radius. allowed: up to 5 %"
               --exit 2 --no-folder ds_data_plate_overlap_out -- ${DS} ${GB_IN}/ds_data_plate_overlap.prm)
  gb_bad_input(ds_data_malformed "ds_malformed\\.data: line 9: non-numeric value '0\\.003x' in field 5 \\(x\\) of Atoms line"
               --exit 2 --no-folder ds_data_malformed_out -- ${DS} ${GB_IN}/ds_data_malformed.prm)
  gb_bad_input(ds_data_missing "Specimen/data file: .*no_such_specimen\\.data: cannot open data file"
               --exit 2 --no-folder ds_data_missing_out -- ${DS} ${GB_IN}/ds_data_missing.prm)
  gb_bad_input(ds_data_with_particles "ds_data_with_particles\\.prm: Particles/number is set, but the spheres come from Specimen/data file = '.*ds_core_specimen\\.data': remove the entry"
               --exit 2 --no-folder ds_data_with_particles_out -- ${DS} ${GB_IN}/ds_data_with_particles.prm)
  gb_bad_input(ds_data_offset "ds_data_offset\\.prm: Specimen/offset = '0, 0\\.004' has 2 numbers. allowed: three"
               --exit 2 --no-folder ds_data_offset_out -- ${DS} ${GB_IN}/ds_data_offset.prm)
  gb_bad_input(ds_ring_segments "Line <2> of file <.*ds_ring_segments\\.prm>.*value 4 for the entry named ring segments.*Integer range 8\\.\\.\\.4096"
               --exit 2 --no-folder ds_ring_segments_out -- ${DS} ${GB_IN}/ds_ring_segments.prm)
  # Time/end time does not end a direct shear run (Shear/displacement does): refused.
  gb_bad_input(ds_end_time "ds_end_time\\.prm: Time/end time = 2 is not used by direct_shear.*Shear/displacement.*remove the entry"
               --exit 2 --no-folder ds_end_time_out -- ${DS} ${GB_IN}/ds_end_time.prm)

  # A specimen prepared elsewhere, sheared here: 320 spheres cored out of the confined benchmark
  # specimen (tests/inputs/ds_core_specimen.data, LAMMPS data file), consolidated at 50 kPa and
  # sheared 0.2 mm (a few seconds). It writes its specimen as data files, which direct_shear
  # takes back (--preview builds the box around them and checks every sphere against the walls).
  # The data file is named relative to the included file (tests/inputs), not to this one.
  file(WRITE ${GB_TEST_WORK}/ds_data_specimen.prm
       "include ${GB_IN}/ds_data_specimen.prm\n"
       "subsection Output\n  set folder = ds_data_specimen_out\n  set overwrite = true\nend\n")
  file(WRITE ${GB_TEST_WORK}/ds_data_readback.prm
       "include ${GB_IN}/ds_data_specimen.prm\nsubsection Specimen\n"
       "  set data file = ${GB_TEST_WORK}/ds_data_specimen_out/specimen.data\n  set offset = 0, 0, 0\nend\n"
       "subsection Output\n  set folder = ds_data_readback_out\n  set overwrite = true\nend\n")
  add_test(NAME direct_shear.data_file.sheared COMMAND ${DS} ds_data_specimen.prm WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.data_file.sheared PROPERTIES FIXTURES_SETUP ds_data LABELS scenario TIMEOUT 300)
  set(DSD ${GB_TEST_WORK}/ds_data_specimen_out/shear.csv)
  # name column statistic lo hi: the servo holds 50 kPa on the 320 spheres (mean of the rows
  # within -10 / +15 %; 52.9 kPa measured); the shear reaches 0.2 mm; the spheres carry shear
  # (peak tau / sigma_n between 0.1 and 1; 18 kPa measured); the consolidated core's void ratio
  # (0.833 measured; the cored specimen is looser than the benchmark's near the ring).
  gb_csv_bands(direct_shear.data_file ${DSD} ds_data
               "normal_stress_held normal_stress_kPa mean 45 57.5"
               "shear_reached shear_displacement_mm last 0.199 0.21"
               "shear_carried shear_stress_kPa max 5 50"
               "initial_void_ratio void_ratio first 0.78 0.90")
  add_test(NAME direct_shear.data_file.own_output_accepted COMMAND ${DS} ds_data_readback.prm --preview
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.data_file.own_output_accepted PROPERTIES FIXTURES_REQUIRED ds_data LABELS scenario)

  # The void-ratio control of the preparation (issue 13, item 5): the reduced-size specimen
  # of the diagnosis (blind_tiny.prm, 450 spheres, seed 1) consolidated with an inter-particle
  # friction of 0.3 held until the shear is looser than the one whose friction is restored when
  # the cap comes down. Measured 0.788 / 0.789 (seeds 1 / 2) against 0.751 / 0.736 with the
  # friction restored at the cap and 0.749 / 0.736 frictionless: +0.04, against a seed sd of
  # about 0.009. Bands: 0.77-0.81 and 0.72-0.765.
  foreach(until cap shear)
    file(WRITE ${GB_TEST_WORK}/ds_friction_until_${until}.prm
         "include ${PROJECT_SOURCE_DIR}/scenarios/diagnose/blind_tiny.prm\n"
         "subsection Preparation\n  set preparation friction = 0.3\n  set preparation friction until = ${until}\nend\n"
         "subsection Shear\n  set displacement = 1e-5\nend\n"
         "subsection Output\n  set folder = ds_friction_until_${until}_out\n  set overwrite = true\nend\n")
    add_test(NAME direct_shear.friction_until_${until}.runs COMMAND ${DS} ds_friction_until_${until}.prm
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(direct_shear.friction_until_${until}.runs PROPERTIES FIXTURES_SETUP ds_until_${until}
                         LABELS scenario TIMEOUT 300)
  endforeach()
  gb_csv_bands(direct_shear.friction_until_shear ${GB_TEST_WORK}/ds_friction_until_shear_out/shear.csv ds_until_shear
               "looser void_ratio first 0.77 0.81")
  gb_csv_bands(direct_shear.friction_until_cap ${GB_TEST_WORK}/ds_friction_until_cap_out/shear.csv ds_until_cap
               "denser void_ratio first 0.72 0.765")
  set_tests_properties(direct_shear.friction_until_shear.runs PROPERTIES
                       PASS_REGULAR_EXPRESSION "particle friction restored to 0.0963 for the shear \\(consolidated with 0.3\\)")
  # A run that shears that specimen (Checkpoint/specimen, as every diagnosis run does) consolidates
  # it again at its own normal stress with the friction still held, so it starts the shear as
  # loose: the same band. (Before, the re-consolidation ran with the shear's friction and the
  # specimen started at about 0.74.)
  file(WRITE ${GB_TEST_WORK}/ds_friction_until_shear_loaded.prm
       "include ${GB_TEST_WORK}/ds_friction_until_shear.prm\n"
       "subsection Checkpoint\n  set specimen = ds_friction_until_shear_out/specimen.ckpt\nend\n"
       "subsection Shear\n  set displacement = 1e-5\nend\n"
       "subsection Output\n  set folder = ds_friction_until_shear_loaded_out\n  set overwrite = true\nend\n")
  add_test(NAME direct_shear.friction_until_shear_loaded.runs COMMAND ${DS} ds_friction_until_shear_loaded.prm
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.friction_until_shear_loaded.runs PROPERTIES FIXTURES_REQUIRED ds_until_shear
                       FIXTURES_SETUP ds_until_shear_loaded LABELS scenario TIMEOUT 300)
  gb_csv_bands(direct_shear.friction_until_shear_loaded ${GB_TEST_WORK}/ds_friction_until_shear_loaded_out/shear.csv
               ds_until_shear_loaded "looser void_ratio first 0.77 0.81")

  # The quick scenario as a regression test with tolerance bands (a few minutes).
  file(WRITE ${GB_TEST_WORK}/ds_regression.prm
       "include ${PROJECT_SOURCE_DIR}/scenarios/direct_shear/quick.prm\n"
       "subsection Output\n  set folder = direct_shear_quick_out\n  set overwrite = true\n"
       "  set progress interval = 60\nend\n")
  add_test(NAME direct_shear.quick_runs COMMAND ${DS} ${GB_TEST_WORK}/ds_regression.prm
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.quick_runs PROPERTIES FIXTURES_SETUP ds_quick LABELS "scenario;slow" TIMEOUT 900)
  foreach(series scene particles contacts walls)
    add_test(NAME direct_shear.vtk_loads.${series}
             COMMAND check_vtk_series ${GB_TEST_WORK}/direct_shear_quick_out/${series}.pvd 4)
    set_tests_properties(direct_shear.vtk_loads.${series} PROPERTIES FIXTURES_REQUIRED ds_quick LABELS scenario)
  endforeach()
  set(DSQ ${GB_TEST_WORK}/direct_shear_quick_out/shear.csv)
  # name column statistic lo hi. Bands: +-20 % about the peak (27.2 kPa; 29.6 kPa since the
  # mesh-contact fix of docs/validation.md, still inside), the void ratio
  # (0.674) and the final dilation (0.20 mm) measured on 2026-12-13; sigma_n within 2 %.
  set(GB_DS_BANDS
      "peak_shear_stress shear_stress_kPa max 21.8 32.6"
      "normal_stress_held normal_stress_kPa mean 49 51"
      "initial_void_ratio void_ratio first 0.64 0.71"
      "dilation vertical_displacement_mm last 0.10 0.30"
      "quasi_static inertial_number max 0 0.001")
  gb_csv_bands(direct_shear.regression ${DSQ} ds_quick ${GB_DS_BANDS})
endif()

# Restart chain: one run of tests/inputs/ds_restart.prm taken to its end through 21
# interruptions, each continued with --restart: 16 stops (a checkpoint and exit 4, the code
# path of SIGTERM), 4 kills with SIGKILL 7000-20000 steps after a checkpoint (rows, frames and
# a half-written CSV line past the checkpoint are left behind) and one SIGTERM from outside at
# an unplanned step; spread over the pour (326000 steps), the consolidation (about 225000)
# and the shear (101685), before and after the displacement profile (50843 steps into the
# shear). Points are steps into a phase, so they stay in their phase when the trajectory
# changes. The shear record, the time series and the .pvd series must be the uninterrupted
# run's byte for byte (no row or frame twice). The chain costs about one run.
if(TARGET direct_shear)
  file(WRITE ${GB_TEST_WORK}/ds_restart_whole.prm
       "include ${GB_IN}/ds_restart.prm\nsubsection Output\n  set folder = ds_restart_whole\n  set overwrite = true\nend\n")
  file(WRITE ${GB_TEST_WORK}/ds_restart_chain.prm
       "include ${GB_IN}/ds_restart.prm\nsubsection Output\n  set folder = ds_restart_chain\nend\n"
       "subsection Checkpoint\n"
       "  set stop at step = pour+30000, pour+90000, pour+210000, pour+290000, consolidation+10000, "
       "consolidation+50000, consolidation+140000, consolidation+190000, shear+3000, shear+20000, shear+35000, "
       "shear+50000, shear+52000, shear+65000, shear+90000, shear+100000\n"
       "  set at steps = pour+140000, consolidation+90000, shear+40000, shear+75000\n"
       "  set kill at step = pour+160000, consolidation+105000, shear+47000, shear+83000\nend\n")
  add_test(NAME direct_shear.restart.whole COMMAND ${DS} ds_restart_whole.prm WORKING_DIRECTORY ${GB_TEST_WORK})
  add_test(NAME direct_shear.restart.chain
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/restart_chain.sh $<TARGET_FILE:direct_shear> ds_restart_chain.prm
                   ds_restart_chain - 14 4 --sigterm 6
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.restart.whole PROPERTIES FIXTURES_SETUP ds_restart LABELS scenario TIMEOUT 900)
  set_tests_properties(direct_shear.restart.chain PROPERTIES FIXTURES_SETUP ds_restart LABELS scenario TIMEOUT 1200)
  foreach(f shear.csv timeseries.csv scene.pvd particles.pvd)
    string(REPLACE "." "_" fname ${f})
    add_test(NAME direct_shear.restart.identical.${fname}
             COMMAND ${CMAKE_COMMAND} -E compare_files ds_restart_whole/${f} ds_restart_chain/${f}
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(direct_shear.restart.identical.${fname} PROPERTIES FIXTURES_REQUIRED ds_restart
                         DEPENDS "direct_shear.restart.whole;direct_shear.restart.chain" LABELS scenario)
  endforeach()
  # A cap that never comes to bear on the specimen: refused at the end of the consolidation
  # instead of shearing a specimen under no load (exit 3, a simulation error).
  gb_bad_input(ds_cap_not_loading "consolidation ended at sigma_n = 0\\.000 kPa, below half of Preparation/normal stress = 50\\.000 kPa.*the cap did not load the specimen"
               --exit 3 -- ${DS} ${GB_IN}/ds_cap_not_loading.prm)
  # A cap that bears late and is below half the target when the consolidation's time is up gets
  # as long again from the moment it bore (the full-size pour under a tall cloud), and shears.
  add_test(NAME direct_shear.late_bearing_cap COMMAND ${DS} ${GB_IN}/ds_late_cap.prm WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.late_bearing_cap PROPERTIES LABELS scenario
    PASS_REGULAR_EXPRESSION "the cap bore on the specimen only 0\\.08[0-9]* s into the consolidation and is at sigma_n = 13\\.[0-9]* kPa when its time is up; consolidating up to 0\\.16[0-9]* s.*consolidated at 5[01]\\.[0-9]* kPa.*direct_shear: done;")
  # Stopped after the extension began (the cap bore 34,000 steps in): the bearing time and the
  # extended limit travel in the checkpoint, and the chain ends as the uninterrupted run.
  file(WRITE ${GB_TEST_WORK}/ds_late_cap_chain.prm
       "include ${GB_IN}/ds_late_cap.prm\nsubsection Output\n  set folder = ds_late_cap_chain\nend\n"
       "subsection Checkpoint\n  set stop at step = consolidation+36000\nend\n")
  set_tests_properties(direct_shear.late_bearing_cap PROPERTIES FIXTURES_SETUP ds_late_cap)
  add_test(NAME direct_shear.late_bearing_cap.restart
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/restart_chain.sh $<TARGET_FILE:direct_shear> ds_late_cap_chain.prm
                   ds_late_cap_chain ds_late_cap_out 1 0
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.late_bearing_cap.restart PROPERTIES FIXTURES_REQUIRED ds_late_cap LABELS scenario)
  # --restart does not combine with modes that start over.
  gb_bad_input(ds_restart_mohr_coulomb "--restart continues the run in Output/folder from its checkpoint and cannot be combined with --mohr-coulomb"
               -- ${DS} ${GB_IN}/ds_restart.prm --restart --mohr-coulomb)
endif()

# Restart chains of the tilting cap on a rotational spring (tests/inputs/ds_restart_tilt.prm)
# and of the loading-frame springs, lateral and vertical (ds_restart_frame.prm), both on the
# soft restart specimen (ds_restart_soft.prm: 320 spheres, about 56000 steps in all, a few
# seconds): each run taken to its end through 5 interruptions, each continued with --restart:
# a stop in the pour (20000 steps into it), a SIGKILL in the consolidation (5000 steps into
# it, 2000 after a checkpoint), a stop in the consolidation (7000), a stop in the shear before
# the displacement profile (2500 steps into the shear; the profile is about 5080 steps into
# it) and a SIGKILL after it (8000, 1500 after a checkpoint). The shear record, the time
# series, the .pvd series and the profile must be the uninterrupted run's byte for byte.
if(TARGET direct_shear)
  foreach(kind tilt frame)
    file(WRITE ${GB_TEST_WORK}/ds_restart_${kind}_whole.prm
         "include ${GB_IN}/ds_restart_${kind}.prm\nsubsection Output\n  set folder = ds_restart_${kind}_whole\n"
         "  set overwrite = true\nend\n")
    file(WRITE ${GB_TEST_WORK}/ds_restart_${kind}_chain.prm
         "include ${GB_IN}/ds_restart_${kind}.prm\nsubsection Output\n  set folder = ds_restart_${kind}_chain\nend\n"
         "subsection Checkpoint\n  set stop at step = pour+20000, consolidation+7000, shear+2500\n"
         "  set at steps = consolidation+3000, shear+6500\n  set kill at step = consolidation+5000, shear+8000\nend\n")
    add_test(NAME direct_shear.restart_${kind}.whole COMMAND ${DS} ds_restart_${kind}_whole.prm
             WORKING_DIRECTORY ${GB_TEST_WORK})
    add_test(NAME direct_shear.restart_${kind}.chain
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/restart_chain.sh $<TARGET_FILE:direct_shear>
                     ds_restart_${kind}_chain.prm ds_restart_${kind}_chain - 3 2
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(direct_shear.restart_${kind}.whole direct_shear.restart_${kind}.chain PROPERTIES
                         FIXTURES_SETUP ds_restart_${kind} LABELS scenario TIMEOUT 300)
    foreach(f shear.csv timeseries.csv scene.pvd displacement_profile_00.csv)
      string(REPLACE "." "_" fname ${f})
      add_test(NAME direct_shear.restart_${kind}.identical.${fname}
               COMMAND ${CMAKE_COMMAND} -E compare_files ds_restart_${kind}_whole/${f} ds_restart_${kind}_chain/${f}
               WORKING_DIRECTORY ${GB_TEST_WORK})
      set_tests_properties(direct_shear.restart_${kind}.identical.${fname} PROPERTIES
                           FIXTURES_REQUIRED ds_restart_${kind}
                           DEPENDS "direct_shear.restart_${kind}.whole;direct_shear.restart_${kind}.chain"
                           LABELS scenario)
    endforeach()
  endforeach()
endif()

# One binary for the FE plates (deal.II + PETSc); the whole binary runs in well under a minute.
file(GLOB FEM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fem/test_*.cc)
if(FEM_TEST_SOURCES AND TARGET fem)
  add_executable(fem_tests ${FEM_TEST_SOURCES})
  target_compile_options(fem_tests PRIVATE ${GB_WARNINGS})
  target_link_libraries(fem_tests PRIVATE fem GTest::gtest GTest::gtest_main ${VTK_LIBRARIES})
  target_compile_definitions(fem_tests PRIVATE GB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(fem_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS fem)
endif()

# One binary for the DEM-FE coupling (links deal.II through fem).
file(GLOB COUPLING_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/coupling/test_*.cc)
if(COUPLING_TEST_SOURCES)
  add_executable(coupling_tests ${COUPLING_TEST_SOURCES})
  target_compile_options(coupling_tests PRIVATE ${GB_WARNINGS} -O2)
  target_link_libraries(coupling_tests PRIVATE lab_compliant GTest::gtest GTest::gtest_main)
  gtest_discover_tests(coupling_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS coupling)
endif()

# Compliant plates and a free-tilting cap: a small coupled run finishes and its series load;
# bad compliant input is refused before the run starts.
if(TARGET direct_shear)
  file(READ ${GB_IN}/ds_compliant.prm GB_COMPLIANT)
  string(REPLACE "include ds_restart.prm" "include ${GB_IN}/ds_restart.prm" GB_COMPLIANT "${GB_COMPLIANT}")
  file(WRITE ${GB_TEST_WORK}/ds_compliant_run.prm
       "${GB_COMPLIANT}subsection Output\n  set folder = ds_compliant_out\n  set overwrite = true\nend\n")
  add_test(NAME direct_shear.compliant.runs COMMAND ${DS} ds_compliant_run.prm WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.compliant.runs PROPERTIES FIXTURES_SETUP ds_compliant LABELS "scenario;coupling" TIMEOUT 900)
  foreach(series scene walls)
    add_test(NAME direct_shear.compliant.vtk_loads.${series}
             COMMAND check_vtk_series ${GB_TEST_WORK}/ds_compliant_out/${series}.pvd 2)
    set_tests_properties(direct_shear.compliant.vtk_loads.${series} PROPERTIES FIXTURES_REQUIRED ds_compliant LABELS scenario)
  endforeach()
  add_test(NAME direct_shear.compliant.plate_deflects
           COMMAND check_csv_band ${GB_TEST_WORK}/ds_compliant_out/shear.csv plate_max_displacement_um max 1e-6 100)
  set_tests_properties(direct_shear.compliant.plate_deflects PROPERTIES FIXTURES_REQUIRED ds_compliant LABELS scenario)
  # Restart of a coupled run with a free-tilting cap: the same run stopped in the pour (step
  # 100000), in the consolidation (60000 steps into it) and killed with SIGKILL in the shear
  # (40000 steps into it, 10000 after a checkpoint), each continued with --restart, writes the uninterrupted
  # run's shear record exactly (the plates' FE state and the cap's tilt are in the checkpoint).
  # After the first stop, a restart with a divergence threshold the first
  # coupling step exceeds (Boundary/divergence fraction = 1e-9: 3 pm on the 3 mm plate) must
  # stop with the diagnosis and leave the checkpoint as it was.
  file(WRITE ${GB_TEST_WORK}/ds_compliant_split.prm
       "${GB_COMPLIANT}subsection Output\n  set folder = ds_compliant_split\nend\n"
       "subsection Checkpoint\n  set stop at step = 100000, consolidation+60000\n  set at steps = shear+30000\n"
       "  set kill at step = shear+40000\nend\n")
  file(WRITE ${GB_TEST_WORK}/ds_compliant_diverge.prm
       "include ds_compliant_split.prm\nsubsection Boundary\n  set divergence fraction = 1e-9\nend\n")
  add_test(NAME direct_shear.compliant_restart.stop
           COMMAND sh -c "rm -rf ds_compliant_split; $<TARGET_FILE:direct_shear> ds_compliant_split.prm; test $? -eq 4 && cp ds_compliant_split/checkpoint.ckpt ds_compliant_kept.ckpt"
           WORKING_DIRECTORY ${GB_TEST_WORK})
  add_test(NAME direct_shear.divergence.stops
           COMMAND ${GB_EXPECT} "simulation failed: compliant boundary: the (bottom|cap) plate's displacement reached .* the coupled solution diverged or the plate is far too soft .*the last checkpoint is kept"
                   -- ${DS} ${GB_TEST_WORK}/ds_compliant_diverge.prm --restart
           WORKING_DIRECTORY ${GB_TEST_WORK})
  add_test(NAME direct_shear.divergence.checkpoint_kept
           COMMAND ${CMAKE_COMMAND} -E compare_files ds_compliant_kept.ckpt ds_compliant_split/checkpoint.ckpt
           WORKING_DIRECTORY ${GB_TEST_WORK})
  add_test(NAME direct_shear.compliant_restart.resume
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/restart_chain.sh $<TARGET_FILE:direct_shear> ds_compliant_split.prm
                   ds_compliant_split - 1 1 --continue
           WORKING_DIRECTORY ${GB_TEST_WORK})
  add_test(NAME direct_shear.compliant_restart.csv_identical
           COMMAND ${CMAKE_COMMAND} -E compare_files ds_compliant_out/shear.csv ds_compliant_split/shear.csv
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(direct_shear.compliant_restart.stop PROPERTIES FIXTURES_SETUP ds_compliant_split
                       LABELS "scenario;coupling" TIMEOUT 600)
  set_tests_properties(direct_shear.divergence.stops PROPERTIES FIXTURES_SETUP ds_compliant_split
                       DEPENDS direct_shear.compliant_restart.stop LABELS "scenario;coupling")
  set_tests_properties(direct_shear.divergence.checkpoint_kept PROPERTIES FIXTURES_SETUP ds_compliant_split
                       DEPENDS direct_shear.divergence.stops LABELS "scenario;coupling")
  set_tests_properties(direct_shear.compliant_restart.resume PROPERTIES FIXTURES_SETUP ds_compliant_split
                       DEPENDS direct_shear.divergence.checkpoint_kept LABELS "scenario;coupling" TIMEOUT 900)
  set_tests_properties(direct_shear.compliant_restart.csv_identical PROPERTIES
                       FIXTURES_REQUIRED "ds_compliant;ds_compliant_split"
                       DEPENDS direct_shear.compliant_restart.resume LABELS "scenario;coupling")
  # A restart with other Boundary entries than the checkpoint's is refused naming them (they
  # are in the parameter hash and the checkpoint records them): a thinner plate, a longer
  # coupling interval, and the rigid boundary instead of the compliant one.
  file(WRITE ${GB_TEST_WORK}/ds_compliant_thinner.prm
       "include ds_compliant_split.prm\nsubsection Boundary\n  set thickness = 0.0025\nend\n")
  file(WRITE ${GB_TEST_WORK}/ds_compliant_interval.prm
       "include ds_compliant_split.prm\nsubsection Boundary\n  set coupling interval = 5\nend\n")
  file(WRITE ${GB_TEST_WORK}/ds_compliant_as_rigid.prm
       "include ds_compliant_split.prm\nsubsection Boundary\n  set model = rigid\nend\n")
  gb_bad_input(ds_restart_boundary_thickness
               "checkpoint 'ds_compliant_split/checkpoint.ckpt': written with other parameters \\(parameter hash [0-9a-f]+, this run [0-9a-f]+\\): Boundary/thickness = 0.0025 here, 0.003 in the checkpoint$"
               --exit 2 -- ${DS} ${GB_TEST_WORK}/ds_compliant_thinner.prm --restart)
  gb_bad_input(ds_restart_boundary_interval
               "written with other parameters .*: Boundary/coupling interval = 5 here, 10 in the checkpoint$"
               --exit 2 -- ${DS} ${GB_TEST_WORK}/ds_compliant_interval.prm --restart)
  gb_bad_input(ds_restart_boundary_model
               "written with other parameters .*: it was written with Boundary/model = compliant, this run has none \\(the rigid boundary\\)$"
               --exit 2 -- ${DS} ${GB_TEST_WORK}/ds_compliant_as_rigid.prm --restart)
  foreach(t thickness interval model)
    set_tests_properties(bad_input.ds_restart_boundary_${t} PROPERTIES FIXTURES_REQUIRED ds_compliant_split
                         DEPENDS direct_shear.compliant_restart.stop LABELS "bad_input;coupling")
  endforeach()
  # name | setting | expected error
  set(GB_COMPLIANT_BAD
      "zero_thickness|thickness = 0|Boundary/thickness = 0.000000 m is not allowed: the plate thickness must be > 0"
      "poisson|Poisson's ratio = 0.5|Boundary.*Poisson ratio = 0.5 must be in .-1, 0.5."
      "mesh_file|mesh file = no_such_plate.msh|no_such_plate.msh"
      "interval|coupling interval = 500|Boundary/coupling interval = 500 steps breaks the stability limit")
  foreach(bad ${GB_COMPLIANT_BAD})
    string(REPLACE "|" ";" b "${bad}")
    list(GET b 0 name)
    list(GET b 1 setting)
    list(GET b 2 regex)
    file(WRITE ${GB_TEST_WORK}/ds_compliant_bad_${name}.prm
         "${GB_COMPLIANT}subsection Boundary\n  set ${setting}\nend\n"
         "subsection Output\n  set folder = ds_compliant_bad_out\nend\n")
    gb_bad_input(ds_compliant_${name} "${regex}"
                 --no-folder ds_compliant_bad_out -- ${DS} ${GB_TEST_WORK}/ds_compliant_bad_${name}.prm)
  endforeach()
endif()

# Particle characterisation (Chapter 5)
# The DEM virtual compression test is fitted with the analysis library.
if(TARGET analysis)
  target_link_libraries(dem_tests PRIVATE analysis)
endif()
# characterize on the shipped (synthetic) example writes the fit, its summary and the PNG;
# the virtual test runs and reports its fit (the 2 % recovery is PlatenCompression.* in
# dem_tests); malformed lab curves are refused naming the line.
if(TARGET characterize)
  set(CH $<TARGET_FILE:characterize>)
  set(CHS ${PROJECT_SOURCE_DIR}/scenarios/characterize)
  add_test(NAME characterize.example_runs
           COMMAND sh -c "rm -rf characterize_specimen1 && \"$0\" \"$1\"" ${CH} ${CHS}/specimen1_synthetic.prm
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(characterize.example_runs PROPERTIES FIXTURES_SETUP char_example LABELS scenario)
  foreach(f fit.csv fit_summary.csv hertz_fit.png shape.csv parameters.prm)
    add_test(NAME characterize.example_writes.${f}
             COMMAND sh -c "test -s \"$0\"" ${GB_TEST_WORK}/characterize_specimen1/${f})
    set_tests_properties(characterize.example_writes.${f} PROPERTIES FIXTURES_REQUIRED char_example LABELS scenario)
  endforeach()
  add_test(NAME characterize.virtual_runs
           COMMAND sh -c "rm -rf characterize_virtual && \"$0\" \"$1\"" ${CH} ${CHS}/virtual_specimen1.prm
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(characterize.virtual_runs PROPERTIES LABELS scenario
                       PASS_REGULAR_EXPRESSION "input E 2400 MPa, fitted [0-9.]+ MPa")
  gb_bad_input(char_missing_column "char_missing_column\\.csv: line 2: missing column 'load_N'"
               --no-folder char_bad_out -- ${CH} ${GB_IN}/char_missing_column.prm)
  gb_bad_input(char_non_numeric "char_non_numeric\\.csv: line 5: column 'load_N': '2O\\.6' is not a finite number"
               --no-folder char_bad_out -- ${CH} ${GB_IN}/char_non_numeric.prm)
  gb_bad_input(char_decreasing "char_decreasing\\.csv: line 6: column 'displacement_mm' decreases from 0\\.03 to 0\\.025"
               --no-folder char_bad_out -- ${CH} ${GB_IN}/char_decreasing.prm)
  gb_bad_input(char_missing_file "Test/curve file = '.*no_such_curve\\.csv': no such file"
               --no-folder char_bad_out -- ${CH} ${GB_IN}/char_missing_file.prm)
endif()
# Each material card of data/materials is accepted by direct_shear as its particle material
# (geometry preview of the quick scenario); the time step printed is the card's Rayleigh step
# (0.2 dt_R of the 1.19 mm spheres), which shows that the card's G and density were taken.
if(TARGET direct_shear)
  set(GB_CARDS "steel_balls|1\\.261[0-9]*e-07" "steel_balls_chapter4|2\\.458[0-9]*e-07"
               "printed_gypsum|4\\.807[0-9]*e-07" "photopolymer|5\\.135[0-9]*e-07")
  foreach(card ${GB_CARDS})
    string(REPLACE "|" ";" c "${card}")
    list(GET c 0 name)
    list(GET c 1 dt)
    file(WRITE ${GB_TEST_WORK}/card_${name}.prm
         "include ${PROJECT_SOURCE_DIR}/scenarios/direct_shear/quick.prm\n"
         "include ${PROJECT_SOURCE_DIR}/data/materials/${name}.prm\n"
         "subsection Output\n  set folder = card_${name}_out\n  set overwrite = true\nend\n")
    add_test(NAME material_card.${name} COMMAND $<TARGET_FILE:direct_shear> ${GB_TEST_WORK}/card_${name}.prm --preview
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(material_card.${name} PROPERTIES LABELS scenario PASS_REGULAR_EXPRESSION "dt = ${dt} s")
  endforeach()
endif()

# Sim-to-real gap diagnosis: bad input, the small blind set (every effect once and a no-effect
# case at reduced size; prints its scores), and the shipped example with its report and plots.
if(TARGET diagnose)
  set(DG $<TARGET_FILE:diagnose>)
  set(DGI ${GB_IN}/diagnose)
  gb_bad_input(diag_missing_column "missing_column\\.csv: missing column 'shear_stress_kPa'"
               --no-folder diag_bad_out -- ${DG} ${DGI}/missing_column.prm)
  gb_bad_input(diag_non_numeric "non_numeric\\.csv.*line 4.*twenty"
               --no-folder diag_bad_out -- ${DG} ${DGI}/non_numeric.prm)
  gb_bad_input(diag_backwards "backwards\\.csv.*(decreas|does not increase)"
               --no-folder diag_bad_out -- ${DG} ${DGI}/backwards.prm)
  gb_bad_input(diag_mismatched_stress "at_100\\.csv: normal_stress_kPa averages 100 kPa, but 50 kPa is declared"
               --no-folder diag_bad_out -- ${DG} ${DGI}/mismatched.prm)
  gb_bad_input(diag_unknown_effect "Diagnosis/effects: unknown effect 'cap_tlit'. known: cap_tilt"
               --no-folder diag_bad_out -- ${DG} ${DGI}/unknown_effect.prm)
  gb_bad_input(diag_prior_out_of_bounds "bad_prior\\.lib: line 1: effect plate_friction: prior -0\\.2, 0\\.5 lies outside the physical bounds 0, 10"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_prior.prm)
  # The ensemble method: a case list with an unknown effect, a magnitude outside the prior,
  # one replicate, a stress the ensemble is not run at; too small a noise ensemble; one lab
  # replicate. Bad input exits with status 2.
  gb_bad_input(diag_case_unknown_effect "bad_case_effect\\.csv: line 3: unknown effect 'cap_tlit'\\. known: cap_tilt"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_case_effect.prm --blind)
  gb_bad_input(diag_case_magnitude "bad_case_magnitude\\.csv: line 1: magnitude 0\\.9 of plate_friction lies outside its prior 0, 0\\.5"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_case_magnitude.prm --blind)
  gb_bad_input(diag_case_replicates "bad_case_replicates\\.csv: line 1: 1 replicate seed\\(s\\). a case needs at least 2"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_case_replicates.prm --blind)
  gb_bad_input(diag_case_stress "bad_case_stress\\.csv: line 1: stress 75 kPa: the baseline ensemble is run at 50 kPa only"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_case_stress.prm --blind)
  gb_bad_input(diag_ensemble_too_small "small_ensemble\\.prm: Ensemble/noise seeds = 8: the noise model needs at least 20 baseline seeds per normal stress"
               --no-folder diag_bad_out -- ${DG} ${DGI}/small_ensemble.prm --blind)
  gb_bad_input(diag_ensemble_one_replicate "one_replicate\\.prm: Lab/curves: 1 replicate\\(s\\) at one normal stress. the ensemble method needs at least 2"
               --no-folder diag_bad_out -- ${DG} ${DGI}/one_replicate.prm)
  # A model discrepancy without its sd.
  gb_bad_input(diag_discrepancy "bad_discrepancy\\.prm: Ensemble/discrepancy: 'peak -0\\.05' is not 'feature offset sd'"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_discrepancy.prm)
  # A negative pair threshold (a number >= 0, realised or none).
  gb_bad_input(diag_pair_threshold "bad_pair_threshold\\.prm: Ensemble/pair threshold = '-1': give a number >= 0, realised or none"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_pair_threshold.prm)
  # The realised pair test without realised runs.
  gb_bad_input(diag_pair_test_realise "bad_pair_test_realise\\.prm: Ensemble/pair threshold = realised: needs realise seeds >= 2"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_pair_test_realise.prm)
  # The reference model's effect seeds: more than its baseline seeds, or with no reference model.
  gb_bad_input(diag_reference_effect_seeds "bad_reference_effect_seeds\\.prm: Ensemble/reference effect seeds = 9: must be 0 or 2 to Ensemble/reference seeds \\(8\\)"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_reference_effect_seeds.prm)
  gb_bad_input(diag_reference_effect_seeds_alone "bad_reference_effect_seeds_alone\\.prm: Ensemble/reference effect seeds = 4: no Ensemble/reference baseline is given"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_reference_effect_seeds_alone.prm)
  # A reference result store that is not there.
  gb_bad_input(diag_reference_store "bad_reference_store\\.prm: Ensemble/reference result store = '.*no_such_store\\.csv\\.gz': no such file"
               --no-folder diag_bad_out -- ${DG} ${DGI}/bad_reference_store.prm)
  # A lab cap-tilt column in mrad (values above 0.2 rad) or under another name (degrees).
  gb_bad_input(diag_tilt_mrad "tilt_mrad\\.csv: cap_tilt_rad = 0\\.4 at data row 2 is not a tilt in radians \\(\\|tilt\\| <= 0\\.2 rad expected\\). if it was recorded in mrad divide by 1000, in degrees multiply by pi/180"
               --no-folder diag_bad_out -- ${DG} ${DGI}/tilt_mrad.prm)
  gb_bad_input(diag_tilt_degrees "tilt_degrees\\.csv: column 'cap_tilt_deg': a cap tilt is read from the column 'cap_tilt_rad' only, in radians, positive when the cap's edge toward which the lower box moves goes down"
               --no-folder diag_bad_out -- ${DG} ${DGI}/tilt_degrees.prm)
  # A result store that is not there; recording without a store file.
  gb_bad_input(diag_missing_store "missing_store\\.prm: Diagnosis/result store = '[^']*/data/diagnosis_store/blind_tiyn\\.csv\\.gz': no such file"
               --no-folder diag_bad_out -- ${DG} ${DGI}/missing_store.prm)
  gb_bad_input(diag_record_without_store "record_without_store\\.prm: Diagnosis/record results = true needs Diagnosis/result store, the file to record into"
               --no-folder diag_bad_out -- ${DG} ${DGI}/record_without_store.prm)
  # A relative file name set in an included file is taken from that file's folder.
  gb_bad_input(diag_included_reference "Ensemble/reference baseline = '[^']*/tests/inputs/diagnose/sub/no_such_reference\\.prm': no such file"
               --no-folder diag_bad_out -- ${DG} ${DGI}/included_reference.prm)
  gb_bad_input(diag_included_baseline "Diagnosis/baseline = '[^']*/tests/inputs/diagnose/sub/no_such_baseline\\.prm': no such file"
               --no-folder diag_bad_out -- ${DG} ${DGI}/included_baseline.prm)
  gb_bad_input(diag_included_curves "/tests/inputs/diagnose/sub/no_such_curve\\.csv: cannot open the lab curve file"
               --no-folder diag_bad_out -- ${DG} ${DGI}/included_curves.prm)
  add_test(NAME bad_input.diag_exit_status_2
           COMMAND sh -c "'${DG}' '${DGI}/bad_case_effect.prm' --blind 2>/dev/null; test $? -eq 2"
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(bad_input.diag_exit_status_2 PROPERTIES LABELS bad_input)

  set(DGS ${PROJECT_SOURCE_DIR}/scenarios/diagnose)
  # The diagnose tests share one simulation cache (a run is keyed by its parameter text, so a
  # run shared by two tests is made once): RESOURCE_LOCK keeps two of them from writing it at
  # once, PROCESSORS 2 is their `Diagnosis/jobs = 2`. The ensemble blind set runs first (the
  # baseline specimen of seed 1 and the seed-1 friction runs that the others take from the cache).
  set(GB_DIAG_PROPERTIES RESOURCE_LOCK diagnose_cache PROCESSORS 2)
  # The small blind set of the test suite (issue 13) is the ensemble method's,
  # diagnose.blind_ensemble_small. The grid method's set, diagnose.blind_small (every effect once
  # and a no-effect case, 11 cases), is registered with -DGB_DIAGNOSE_GRID_BLIND=ON: its answers
  # follow the realisation (docs/diagnosis.md, "Small blind set"), it asserts only that every
  # case runs and top-1 >= 1 of 10 (random answers among the 10 effects and "none" reach that
  # in 1 - (10/11)^10 = 61 % of draws), and every effect's runs on the simulator are the shipped
  # example's below, which fails if one of them fails.
  option(GB_DIAGNOSE_GRID_BLIND "Register ctest diagnose.blind_small (the grid method's blind set, about 4 minutes on 2 cores)" OFF)
  if(GB_DIAGNOSE_GRID_BLIND)
    file(WRITE ${GB_TEST_WORK}/diagnose_blind_small.prm
         "include ${DGS}/blind_small.prm\n"
         "subsection Diagnosis\n  set baseline = ${DGS}/blind_tiny.prm\n  set effect library = ${DGS}/effects.lib\n"
         "  set cache folder = ${GB_TEST_WORK}/diagnose_cache\nend\n"
         "subsection Output\n  set folder = diagnose_blind_small\n  set overwrite = true\nend\n")
    add_test(NAME diagnose.blind_small
             COMMAND ${DG} ${GB_TEST_WORK}/diagnose_blind_small.prm --blind --require-top1 0.1
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(diagnose.blind_small PROPERTIES LABELS "scenario;slow" TIMEOUT 1200 ${GB_DIAG_PROPERTIES}
                         DEPENDS diagnose.blind_ensemble_small)
  endif()
  # The ensemble method's blind set (docs/diagnosis.md, "Ensemble blind set of the test
  # suite"): 2 no-effect and 3 single-effect cases of a fixed list on the reduced-size model.
  # It fails if a no-effect case is attributed to an effect (--require-false-rate 0), if fewer
  # than 60 % of the detectable cases are named (--require-top1 0.6: 2 of 3), if no case is
  # detectable, or if a case is not diagnosed. Two simulations at a time (each is its own
  # process with its own seed, so the answers do not depend on `jobs`).
  file(WRITE ${GB_TEST_WORK}/diagnose_blind_ensemble_small.prm
       "include ${DGS}/blind_ensemble_small.prm\n"
       "subsection Diagnosis\n  set baseline = ${DGS}/blind_tiny.prm\n  set effect library = ${DGS}/effects.lib\n"
       "  set cache folder = ${GB_TEST_WORK}/diagnose_cache\nend\n"
       "subsection Blind\n  set case list = ${DGS}/blind_ensemble_small_cases.csv\nend\n"
       "subsection Output\n  set folder = diagnose_blind_ensemble_small\n  set overwrite = true\nend\n")
  add_test(NAME diagnose.blind_ensemble_small
           COMMAND ${DG} ${GB_TEST_WORK}/diagnose_blind_ensemble_small.prm --blind --require-top1 0.6 --require-false-rate 0
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(diagnose.blind_ensemble_small PROPERTIES LABELS "scenario;slow" TIMEOUT 1800 ${GB_DIAG_PROPERTIES})
  # One preparation path (issue 13, item 2): magnitude 0 of each preparation-stage effect
  # (void_ratio_offset, ring_gap) is the baseline's run, shear.csv byte for byte.
  file(WRITE ${GB_TEST_WORK}/diagnose_check_preparation.prm
       "include ${DGS}/blind_ensemble_small.prm\n"
       "subsection Diagnosis\n  set baseline = ${DGS}/blind_tiny.prm\n  set effect library = ${DGS}/effects.lib\n"
       "  set effects = void_ratio_offset, ring_gap\n"
       "  set cache folder = ${GB_TEST_WORK}/diagnose_cache\nend\n")
  add_test(NAME diagnose.one_preparation_path
           COMMAND ${DG} ${GB_TEST_WORK}/diagnose_check_preparation.prm --check-preparation
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(diagnose.one_preparation_path PROPERTIES LABELS scenario TIMEOUT 600 ${GB_DIAG_PROPERTIES}
                       DEPENDS diagnose.blind_ensemble_small)
  # The shipped result store (data/diagnosis_store/blind_tiny.csv.gz) serves the whole Table 3.6
  # diagnosis of docs/diagnosis.md (the blind-size ensemble and the quick-size reference) from
  # an empty cache without one simulation, and its answer is the documented one. A change of
  # blind_tiny.prm, blind_quick.prm or the effect library changes the runs' keys: record the
  # store again (docs/diagnosis.md, "Result store"); the timeout keeps this from running 35 min.
  # gb_diagnose_from_store(NAME PRM RUNS ANSWER TIMEOUT): diagnose.NAME runs the shipped PRM from an
  # empty cache and requires that all RUNS come from its result store (nothing simulated) and
  # that the verdict line holds ANSWER.
  function(gb_diagnose_from_store name prm runs answer timeout)
    file(WRITE ${GB_TEST_WORK}/diagnose_${name}.prm
         "include ${DGS}/${prm}\n"
         "subsection Diagnosis\n  set cache folder = ${GB_TEST_WORK}/diagnose_${name}_cache\nend\n"
         "subsection Output\n  set folder = diagnose_${name}\n  set overwrite = true\nend\n")
    add_test(NAME diagnose.${name}
             COMMAND sh -c "rm -rf '${GB_TEST_WORK}/diagnose_${name}_cache' && out=$('${DG}' '${GB_TEST_WORK}/diagnose_${name}.prm' 2>&1) && echo \"$out\" | tail -n 3 && echo \"$out\" | grep -q '(0 simulations run, 0 cached, ${runs} from the result store)' && echo \"$out\" | grep -q '${answer}'"
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(diagnose.${name} PROPERTIES LABELS scenario TIMEOUT ${timeout})
  endfunction()
  gb_diagnose_from_store(table36_from_store table36_ensemble.prm 1074
                         "Not detectable at this specimen size: the best effect, void_ratio_offset" 180)
  # The same rows against the quick-size ensemble itself (table36_quick.prm, 990 runs at the three
  # stresses in data/diagnosis_store/blind_quick.csv.gz): nothing is simulated, and the answer is
  # the documented one (docs/diagnosis.md, "Real data with the ensemble method").
  gb_diagnose_from_store(table36_quick_from_store table36_quick.prm 990
                         "Not detectable at this specimen size: the best effect, particle_stiffness" 120)
  # The blind-size library carried to the quick size by a scale per effect and stress
  # (table36_multifidelity.prm: its 1,074 runs in blind_tiny.csv.gz, the reference's 180 effect
  # runs in blind_quick.csv.gz): nothing is simulated, the scales are reported, and the answer
  # is the documented one (docs/diagnosis.md, "Multi-fidelity: a scale per effect").
  gb_diagnose_from_store(table36_multifidelity_from_store table36_multifidelity.prm 1254
                         "Not detectable at this specimen size: the best effect, void_ratio_offset" 180)
  # The scales held out (scripts/ensemble_shifts.py --scales on that report): at the 116
  # magnitude x stress pairs other than the ones the scales were measured at, the scaled
  # blind-size peak shift meets the quick-size one with the rms z and the count of |z| > 2 that
  # docs/diagnosis.md gives (0.72 and 1; 0.88 and 4 with the constant offset alone).
  add_test(NAME ensemble_shifts.scales_held_out
           COMMAND sh -c "out=$(${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/ensemble_shifts.py --library ${DGS}/effects_blind_study.lib --stress 50,100,150 --scales ${GB_TEST_WORK}/diagnose_table36_multifidelity_from_store/report.md ${PROJECT_SOURCE_DIR}/data/diagnosis_store/blind_tiny.csv.gz ${PROJECT_SOURCE_DIR}/data/diagnosis_store/blind_quick.csv.gz) && echo \"$out\" | tail -n 5 && echo \"$out\" | grep -q '^all (116), scaled: rms z 0.72, |z| > 2 in 1$' && echo \"$out\" | grep -q '^all (116), rho = 1: rms z 0.88, |z| > 2 in 4$'")
  set_tests_properties(ensemble_shifts.scales_held_out PROPERTIES LABELS scenario TIMEOUT 120
                       DEPENDS diagnose.table36_multifidelity_from_store)
  # A prior on the void ratio reached (effects.lib's void_ratio, Delta e -0.05 to +0.05) on the
  # peak of N-50-D at the blind size, from the result store (its 30 design runs recorded with
  # the ensemble's): nothing is simulated, the map is built, the prior, the mode, the interval
  # and the detectability are on the Delta e scale.
  file(WRITE ${GB_TEST_WORK}/diagnose_void_ratio_prior.prm
       "include ${DGS}/tiny_detectability.prm\n"
       "subsection Diagnosis\n  set effect library = ${DGS}/effects.lib\n  set effects = void_ratio\n"
       "  set cache folder = ${GB_TEST_WORK}/diagnose_vr_cache\nend\n"
       "subsection Lab\n  set table rows = N-50-D\n  set table material = ball_bearings\n  set table replicates = 3\nend\n"
       "subsection Output\n  set folder = diagnose_void_ratio_prior\n  set overwrite = true\nend\n")
  add_test(NAME diagnose.void_ratio_prior_from_store
           COMMAND sh -c "rm -rf '${GB_TEST_WORK}/diagnose_vr_cache' && out=$('${DG}' '${GB_TEST_WORK}/diagnose_void_ratio_prior.prm' 2>&1) && echo \"$out\" | tail -n 2 && echo \"$out\" | grep -q 'void_ratio: prior on the void ratio reached, Delta e -0.05 to +0.05' && echo \"$out\" | grep -q '(0 simulations run, 0 cached, 60 from the result store)' && grep -q '^| void_ratio | Delta e -0.05 to +0.05 (through Preparation/preparation friction, designed over 0 - 0.5) | [0-9.]* (Delta e [-+0-9.]*) | ' diagnose_void_ratio_prior/report.md && grep -q '^| void_ratio | [-0-9.]* | [0-9.]* | [a-z]* | [0-9.]* (Delta e [-+0-9.]*) | [0-9.]* (Delta e [-+0-9.]*) - [0-9.]* (Delta e [-+0-9.]*) | ' diagnose_void_ratio_prior/report.md"
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(diagnose.void_ratio_prior_from_store PROPERTIES LABELS scenario TIMEOUT 120)
  # The shipped example: every effect of the library at 3 grid magnitudes on seed 1 (from the
  # cache where the other diagnose tests made them; the grid blind set, when registered, makes
  # all of them). It fails if any of its simulations fails or is skipped.
  set(DGX ${PROJECT_SOURCE_DIR}/data/diagnosis_example)
  file(WRITE ${GB_TEST_WORK}/diagnose_example.prm
       "include ${DGS}/example_curves.prm\n"
       "subsection Diagnosis\n  set baseline = ${DGS}/blind_tiny.prm\n  set effect library = ${DGS}/effects.lib\n"
       "  set cache folder = ${GB_TEST_WORK}/diagnose_cache\nend\n"
       "subsection Lab\n  set curves = ${DGX}/lab_1.csv, ${DGX}/lab_2.csv, ${DGX}/lab_3.csv\nend\n"
       "subsection Output\n  set folder = diagnose_example\n  set overwrite = true\nend\n")
  add_test(NAME diagnose.example_runs COMMAND ${DG} ${GB_TEST_WORK}/diagnose_example.prm WORKING_DIRECTORY ${GB_TEST_WORK})
  set(GB_DIAG_EXAMPLE_AFTER diagnose.blind_ensemble_small diagnose.one_preparation_path)
  if(GB_DIAGNOSE_GRID_BLIND)
    list(APPEND GB_DIAG_EXAMPLE_AFTER diagnose.blind_small)
  endif()
  set_tests_properties(diagnose.example_runs PROPERTIES FIXTURES_SETUP diag_example DEPENDS "${GB_DIAG_EXAMPLE_AFTER}"
                       FAIL_REGULAR_EXPRESSION "diagnose: a run (failed|was skipped)"
                       LABELS scenario TIMEOUT 900 ${GB_DIAG_PROPERTIES})
  foreach(f report.md curves.png gaps.png)
    add_test(NAME diagnose.example_writes.${f} COMMAND sh -c "test -s diagnose_example/${f}"
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(diagnose.example_writes.${f} PROPERTIES FIXTURES_REQUIRED diag_example LABELS scenario)
  endforeach()
endif()

# The distributed step (dem/mpi_domain.h) on 2 and 3 ranks against the serial one, under
# mpirun (3 ranks oversubscribe a 2-core machine). Label mpi (not dem: the sanitizer stage
# runs the dem label without MPI).
add_executable(dem_mpi_tests mpi/test_mpi.cc)
target_compile_options(dem_mpi_tests PRIVATE ${GB_WARNINGS} -O2)
target_link_libraries(dem_mpi_tests PRIVATE dem GTest::gtest MPI::MPI_CXX)
# dem_mpi.np2 writes a checkpoint that dem_mpi.np3 restarts from on 3 ranks.
# A rank waiting in a collective yields its core (3 ranks share 2 cores here).
set(GB_MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;OMPI_MCA_mpi_yield_when_idle=1")
set(GB_MPI_CKPT ${GB_TEST_WORK}/mpi_box_2ranks.ckpt)
foreach(np 2 3)
  add_test(NAME dem_mpi.np${np}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe
                   ${MPIEXEC_PREFLAGS} $<TARGET_FILE:dem_mpi_tests> ${MPIEXEC_POSTFLAGS})
endforeach()
set_tests_properties(dem_mpi.np2 PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2
  FIXTURES_SETUP mpi_checkpoint ENVIRONMENT "${GB_MPI_ENV};GB_MPI_CHECKPOINT_OUT=${GB_MPI_CKPT}")
set_tests_properties(dem_mpi.np3 PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2
  FIXTURES_REQUIRED mpi_checkpoint ENVIRONMENT "${GB_MPI_ENV};GB_MPI_CHECKPOINT_IN=${GB_MPI_CKPT}")

# The settle executable on 1, 2 and 3 ranks (3 oversubscribed): the distributed runs write the
# serial run's time series to round-off (every value within 1e-9 relative), and the 2-rank
# series (one piece per rank under each frame's .pvtu / .pvtp, 300 particles in each) loads in VTK.
foreach(np 1 2 3)
  file(WRITE ${GB_TEST_WORK}/settle_dense_np${np}.prm
       "include ${GB_IN}/settle_dense.prm\nsubsection Output\n  set folder = settle_dense_np${np}_out\n  set overwrite = true\nend\n")
  if(np EQUAL 1)
    add_test(NAME settle.mpi.np1 COMMAND settle settle_dense_np1.prm WORKING_DIRECTORY ${GB_TEST_WORK})
  else()
    add_test(NAME settle.mpi.np${np}
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:settle> ${MPIEXEC_POSTFLAGS} settle_dense_np${np}.prm
             WORKING_DIRECTORY ${GB_TEST_WORK})
    add_test(NAME settle.mpi.np${np}_matches_serial
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_csv.py
                     ${GB_TEST_WORK}/settle_dense_np1_out/timeseries.csv
                     ${GB_TEST_WORK}/settle_dense_np${np}_out/timeseries.csv 1e-9)
    set_tests_properties(settle.mpi.np${np}_matches_serial PROPERTIES LABELS mpi
                         FIXTURES_REQUIRED "settle_dense_np1;settle_dense_np${np}")
  endif()
  set_tests_properties(settle.mpi.np${np} PROPERTIES LABELS mpi TIMEOUT 300 PROCESSORS 2
                       FIXTURES_SETUP settle_dense_np${np} ENVIRONMENT "${GB_MPI_ENV}")
endforeach()
foreach(series particles scene)
  add_test(NAME settle.mpi.np2_vtk_loads.${series}
           COMMAND check_vtk_series ${GB_TEST_WORK}/settle_dense_np2_out/${series}.pvd 5 300)
  set_tests_properties(settle.mpi.np2_vtk_loads.${series} PROPERTIES LABELS mpi FIXTURES_REQUIRED settle_dense_np2)
endforeach()
# direct_shear on 2 and 3 ranks (restarts across rank counts, a serial specimen sheared on 2).
include(${CMAKE_CURRENT_SOURCE_DIR}/mpi/direct_shear_mpi.cmake)
# diagnose with every simulation on 2 ranks (Diagnosis/ranks per simulation = 2, a cache of
# its own): the one-preparation-path check on 2-rank runs, magnitude 0 of void_ratio_offset
# and ring_gap giving the 2-rank baseline's shear.csv byte for byte; then every run's log
# shows it ran on 2 ranks.
if(TARGET diagnose)
  file(WRITE ${GB_TEST_WORK}/diagnose_mpi_preparation.prm
       "include ${GB_TEST_WORK}/diagnose_check_preparation.prm\n"
       "subsection Diagnosis\n  set ranks per simulation = 2\n  set jobs = 1\n"
       "  set cache folder = ${GB_TEST_WORK}/diagnose_mpi_cache\nend\n")
  add_test(NAME diagnose.mpi.np2_one_preparation_path
           COMMAND sh -c "rm -rf diagnose_mpi_cache && $<TARGET_FILE:diagnose> diagnose_mpi_preparation.prm --check-preparation"
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(diagnose.mpi.np2_one_preparation_path PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2
                       ENVIRONMENT "${GB_MPI_ENV}" FIXTURES_SETUP diag_mpi
                       PASS_REGULAR_EXPRESSION "ring_gap at its baseline value .*byte for byte")
  add_test(NAME diagnose.mpi.np2_runs_on_2_ranks
           COMMAND sh -c "n=$(ls diagnose_mpi_cache/*.log | wc -l); r=$(grep -l 'direct_shear: 2 ranks;' diagnose_mpi_cache/*.log | wc -l); echo \"$r of $n runs on 2 ranks\"; [ $n -ge 4 ] && [ $r -eq $n ]"
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(diagnose.mpi.np2_runs_on_2_ranks PROPERTIES LABELS mpi FIXTURES_REQUIRED diag_mpi)
endif()

# The direct shear procedure has no function over 80 lines and each scenario main is under 80
# (docs/architecture.md).
add_test(NAME architecture.function_length
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/check_function_length.py ${PROJECT_SOURCE_DIR})
