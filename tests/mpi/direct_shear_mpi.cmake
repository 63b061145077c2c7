# direct_shear under mpirun (included by tests/CMakeLists.txt; label mpi). The specimen is
# the soft restart specimen with both loading-frame springs (tests/inputs/ds_restart_frame.prm:
# 320 spheres, about 60000 steps; the spring-mounted upper box is a body of the simulation and
# the cap hangs on a frame spring), so the rigid bodies, the glued-body loads and the frame
# state are exercised across the ranks. Its serial run is direct_shear.restart_frame.whole.
#
# What is compared, and why so: a direct shear run is chaotic. A 2e-16 relative change of
# gravity (serial) moves the shear record by 2e-4 relative within 500 steps of shear. So the
# distributed runs reproduce the serial one to round-off only over a stated window, and
# within the scatter between seeds after it:
#  - the time series of the pour to step 16000 (the first contacts form at about step 14000)
#    within 1e-6 relative (1e-12 absolute: wall forces that are zero up to round-off);
#  - the shear record within 3 sqrt(2) seed standard deviations of the serial run: the void
#    ratio at the start of the shear (sd 0.0112 over seeds 1-8 of this specimen), the mean
#    shear stress (sd 2.47 kPa), the mean normal stress (sd 0.077 kPa) and the mean
#    coordination number (sd 0.065). The runs are deterministic: such a check either holds
#    for a build or does not.
#  - a 2-rank run stopped 3000 steps into the shear (a portable checkpoint) and continued on
#    1 and on 3 ranks writes the uninterrupted 2-rank run's first 7 rows of shear.csv (the
#    seventh 51 steps after the restart) within 1e-6 relative;
#  - the serial run's consolidated specimen (specimen.ckpt, the serial format) sheared on 2
#    ranks writes the serial shear of that specimen's first 4 rows within 1e-6 relative;
#  - the 2-rank series (gathered to rank 0) load in VTK.
# The command line of direct_shear on np ranks (1: without mpirun), into var.
function(gb_ds_launch var np)
  if(np EQUAL 1)
    set(${var} $<TARGET_FILE:direct_shear> PARENT_SCOPE)
  else()
    set(${var} "${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe ${MPIEXEC_PREFLAGS} $<TARGET_FILE:direct_shear> ${MPIEXEC_POSTFLAGS}"
        PARENT_SCOPE)
  endif()
endfunction()
# ctest `name`: direct_shear prm on np ranks must stop at its Checkpoint/stop at step (exit 4);
# sets up fixture `name`'s fixture.
function(gb_ds_stop_test name np prm fixture)
  gb_ds_launch(launch ${np})
  add_test(NAME ${name}
           COMMAND sh -c "${launch} ${prm} > ${name}.log 2>&1; rc=$?; test $rc -eq 4 || { tail -n 20 ${name}.log; echo exit $rc, expected 4; exit 1; }"
           WORKING_DIRECTORY ${GB_TEST_WORK})
  set_tests_properties(${name} PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2 FIXTURES_SETUP ${fixture}
                       ENVIRONMENT "${GB_MPI_ENV}")
endfunction()

if(TARGET direct_shear)
  set(GB_DS_MPI ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG})
  set(GB_DS_MPI_POST ${MPIEXEC_PREFLAGS} $<TARGET_FILE:direct_shear> ${MPIEXEC_POSTFLAGS})
  set(GB_DS_REF ${GB_TEST_WORK}/ds_restart_frame_whole)
  foreach(np 2 3)
    file(WRITE ${GB_TEST_WORK}/ds_mpi_np${np}.prm
         "include ${GB_IN}/ds_restart_frame.prm\nsubsection Output\n  set folder = ds_mpi_np${np}\n"
         "  set overwrite = true\nend\n")
    add_test(NAME direct_shear.mpi.np${np}
             COMMAND ${GB_DS_MPI} ${np} --oversubscribe ${GB_DS_MPI_POST} ds_mpi_np${np}.prm
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(direct_shear.mpi.np${np} PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2
                         FIXTURES_SETUP ds_mpi_np${np} ENVIRONMENT "${GB_MPI_ENV}")
    add_test(NAME direct_shear.mpi.np${np}_pour_matches_serial
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_csv.py
                     ${GB_DS_REF}/timeseries.csv ${GB_TEST_WORK}/ds_mpi_np${np}/timeseries.csv 1e-6 1e-12
                     --steps 0 16000)
    add_test(NAME direct_shear.mpi.np${np}_shear_within_seed_scatter
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/within_scatter.py
                     ${GB_DS_REF}/shear.csv ${GB_TEST_WORK}/ds_mpi_np${np}/shear.csv
                     void_ratio first 0.0475 shear_stress_kPa mean 10.5 normal_stress_kPa mean 0.33
                     coordination_number mean 0.28)
    set_tests_properties(direct_shear.mpi.np${np}_pour_matches_serial
                         direct_shear.mpi.np${np}_shear_within_seed_scatter PROPERTIES LABELS mpi
                         FIXTURES_REQUIRED "ds_mpi_np${np};ds_restart_frame")
  endforeach()
  # The frames are one piece per rank (.pvtu / .pvtp); each particle frame holds all 320.
  foreach(series particles scene)
    add_test(NAME direct_shear.mpi.np2_vtk_loads.${series}
             COMMAND check_vtk_series ${GB_TEST_WORK}/ds_mpi_np2/${series}.pvd 2 320)
    set_tests_properties(direct_shear.mpi.np2_vtk_loads.${series} PROPERTIES LABELS mpi
                         FIXTURES_REQUIRED ds_mpi_np2)
  endforeach()

  # Stopped on 2 ranks, continued on 1 and on 3.
  file(WRITE ${GB_TEST_WORK}/ds_mpi_stop.prm
       "include ${GB_IN}/ds_restart_frame.prm\nsubsection Output\n  set folder = ds_mpi_stop\n"
       "  set overwrite = true\nend\nsubsection Checkpoint\n  set stop at step = shear+3000\nend\n")
  gb_ds_stop_test(direct_shear.mpi.stop_np2 2 ds_mpi_stop.prm ds_mpi_stop)
  foreach(np 1 3)
    file(WRITE ${GB_TEST_WORK}/ds_mpi_restart_np${np}.prm
         "include ${GB_IN}/ds_restart_frame.prm\nsubsection Output\n  set folder = ds_mpi_restart_np${np}\nend\n")
    gb_ds_launch(launch ${np})
    add_test(NAME direct_shear.mpi.restart_np${np}
             COMMAND sh -c "rm -rf ds_mpi_restart_np${np} && cp -r ds_mpi_stop ds_mpi_restart_np${np} && ${launch} ds_mpi_restart_np${np}.prm --restart"
             WORKING_DIRECTORY ${GB_TEST_WORK})
    set_tests_properties(direct_shear.mpi.restart_np${np} PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2
                         FIXTURES_REQUIRED ds_mpi_stop FIXTURES_SETUP ds_mpi_restart_np${np}
                         ENVIRONMENT "${GB_MPI_ENV}")
    add_test(NAME direct_shear.mpi.restart_np${np}_continues_np2
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_csv.py
                     ${GB_TEST_WORK}/ds_mpi_np2/shear.csv ${GB_TEST_WORK}/ds_mpi_restart_np${np}/shear.csv 1e-6 1e-12
                     --rows 7)
    set_tests_properties(direct_shear.mpi.restart_np${np}_continues_np2 PROPERTIES LABELS mpi
                         FIXTURES_REQUIRED "ds_mpi_np2;ds_mpi_restart_np${np}")
  endforeach()

  # The serial run's specimen (serial checkpoint format) sheared on 1 and on 2 ranks.
  foreach(np 1 2)
    file(WRITE ${GB_TEST_WORK}/ds_mpi_specimen_np${np}.prm
         "include ${GB_IN}/ds_restart_frame.prm\nsubsection Output\n  set folder = ds_mpi_specimen_np${np}\n"
         "  set overwrite = true\nend\nsubsection Checkpoint\n  set specimen = ${GB_DS_REF}/specimen.ckpt\nend\n")
    if(np EQUAL 1)
      add_test(NAME direct_shear.mpi.specimen_np1 COMMAND direct_shear ds_mpi_specimen_np1.prm
               WORKING_DIRECTORY ${GB_TEST_WORK})
    else()
      add_test(NAME direct_shear.mpi.specimen_np2
               COMMAND ${GB_DS_MPI} 2 ${GB_DS_MPI_POST} ds_mpi_specimen_np2.prm WORKING_DIRECTORY ${GB_TEST_WORK})
    endif()
    set_tests_properties(direct_shear.mpi.specimen_np${np} PROPERTIES LABELS mpi TIMEOUT 600 PROCESSORS 2
                         FIXTURES_REQUIRED ds_restart_frame FIXTURES_SETUP ds_mpi_specimen_np${np}
                         ENVIRONMENT "${GB_MPI_ENV}")
  endforeach()
  add_test(NAME direct_shear.mpi.specimen_np2_matches_serial
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_csv.py
                   ${GB_TEST_WORK}/ds_mpi_specimen_np1/shear.csv ${GB_TEST_WORK}/ds_mpi_specimen_np2/shear.csv
                   1e-6 1e-12 --rows 4)
  set_tests_properties(direct_shear.mpi.specimen_np2_matches_serial PROPERTIES LABELS mpi
                       FIXTURES_REQUIRED "ds_mpi_specimen_np1;ds_mpi_specimen_np2")
endif()

# The FE-coupled case: the soft restart specimen on compliant gypsum plates (coupling every 5
# steps, the most its stability limit allows here) with a free cap, stopped 19000 steps into
# the pour (exit 4) on 1 and on 2 ranks: the 2-rank time series, the compliant plate walls'
# loads among its columns, is the serial one within 1e-6 relative to step 16000 (contacts
# from about step 14000; each rank solves the plates from the summed vertex loads).
if(TARGET direct_shear)
  file(WRITE ${GB_TEST_WORK}/ds_mpi_fe.prm
       "include ${GB_IN}/ds_restart_soft.prm\nsubsection Boundary\n  set model = compliant\n"
       "  set plate material = gypsum\n  set thickness = 0.003\n  set cell size = 0.0015\n"
       "  set coupling interval = 5\nend\nsubsection Cap\n  set tilt = free\n  set mass = 0.01\nend\n"
       "subsection Checkpoint\n  set stop at step = pour+19000\nend\n")
  foreach(np 1 2)
    file(WRITE ${GB_TEST_WORK}/ds_mpi_fe_np${np}.prm
         "include ds_mpi_fe.prm\nsubsection Output\n  set folder = ds_mpi_fe_np${np}\n  set overwrite = true\nend\n")
    gb_ds_stop_test(direct_shear.mpi.fe_np${np} ${np} ds_mpi_fe_np${np}.prm ds_mpi_fe_np${np})
  endforeach()
  add_test(NAME direct_shear.mpi.fe_np2_wall_loads_match_serial
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/compare_csv.py
                   ${GB_TEST_WORK}/ds_mpi_fe_np1/timeseries.csv ${GB_TEST_WORK}/ds_mpi_fe_np2/timeseries.csv
                   1e-6 1e-12 --steps 0 16000)
  set_tests_properties(direct_shear.mpi.fe_np2_wall_loads_match_serial PROPERTIES LABELS mpi
                       FIXTURES_REQUIRED "ds_mpi_fe_np1;ds_mpi_fe_np2")
endif()
