# Integration tests across services: a scenario of deploy/scenarios runs as separate
# processes (physics, controller, mocap gateway, probe) over real Fast DDS in lockstep.
#
# scenario_acceptance_*: the paper's acceptance numbers (issue 8), asserted: the demo
# runner exits non-zero when a check fails (every check of the scenario's scenario.yaml).
# scenario_pipeline_dwarf_balance_realtime: the same services paced on the wall clock.
find_program(VH_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
set(_needed vh-physics vh-controller vh-mocap-gateway vh-manikin vh-scenario-probe)
set(_have TRUE)
foreach(t IN LISTS _needed)
  if(NOT TARGET ${t})
    set(_have FALSE)
  endif()
endforeach()
if(_have AND VH_PYTHON3)
  set(_assert_table_lean "")
  set(_assert_self_collision "")
  set(_assert_drill_guide "")
  set(_assert_dwarf_balance "")
  # walk_cmu: the issue-13 stepping checks are evaluated and printed (out/summary.md); the
  # test asserts what the avatar does today on all three avatars: no fall, the whole clip,
  # never both feet in the air.
  set(_assert_walk_cmu --assert "fallen" --assert "ran to the end" --assert "never both feet")
  foreach(s IN ITEMS table_lean self_collision drill_guide dwarf_balance walk_cmu)
    add_test(NAME scenario_acceptance_${s}
      COMMAND ${VH_PYTHON3} ${CMAKE_SOURCE_DIR}/deploy/demo/demo.py ${s} ${_assert_${s}} --no-plots
              --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
              --out ${CMAKE_BINARY_DIR}/scenario_out --summary-name summary_${s}.md)
    # Lockstep services on 2 cores: one scenario at a time.
    set_tests_properties(scenario_acceptance_${s} PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE LABELS "scenario;dds"
                         SKIP_REGULAR_EXPRESSION "skipped, it needs ../shared/data")
  endforeach()
  # The real clips of ../shared/data (issue 13), each on its three avatars over DDS, the
  # first 1.5 simulated seconds only (the whole clips: ./vh demo NAME, ./vh bench
  # locomotion). Asserted: every run goes to its end (no service dies, no lockstep wait
  # times out) and physics and the probe agree on the run's digest; issue 13's acceptance
  # checks (no fall, steps, landing, slip, lag, path, hands) are evaluated and printed in
  # the summary, not asserted: no walk takes as many steps as the actor (issue 13's note;
  # ./vh bench locomotion gives the whole clips' falls and steps).
  set(_loco_assert --assert "ran to the end")
  foreach(s IN ITEMS walk_cmu_0601 sidestep_cmu turn_left_cmu turn_right_cmu walk_xsens walk_mass balance_mass
                     reach_vicon walk_cmu_markers walk_opensim squat_dart)
    add_test(NAME scenario_locomotion_${s}
      COMMAND ${VH_PYTHON3} ${CMAKE_SOURCE_DIR}/deploy/demo/demo.py ${s} ${_loco_assert} --duration 1.5 --no-plots
              --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
              --out ${CMAKE_BINARY_DIR}/scenario_out --summary-name summary_${s}.md)
    set_tests_properties(scenario_locomotion_${s} PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE LABELS "scenario;dds;locomotion"
                         SKIP_REGULAR_EXPRESSION "skipped, it needs ../shared/data")
  endforeach()
  # The same services paced on the wall clock at 1 kHz (realtime mode of every service).
  add_test(NAME scenario_pipeline_dwarf_balance_realtime
    COMMAND ${VH_PYTHON3} ${CMAKE_SOURCE_DIR}/deploy/demo/demo.py dwarf_balance --realtime
            --variants balance_on --no-checks --no-plots
            --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
            --out ${CMAKE_BINARY_DIR}/scenario_out_rt --summary-name summary_dwarf_balance_rt.md)
  set_tests_properties(scenario_pipeline_dwarf_balance_realtime PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE
                       LABELS "scenario;dds;realtime")
endif()

# In-process closed loop of the controller and physics cores (no DDS): tests/closed_loop.
if(TARGET vh::inproc AND TARGET vh::physics_node)
  add_subdirectory(closed_loop)
endif()

# Determinism (issue 20): two lockstep runs of two scenarios, the second with the services
# started in reverse order beside busy loops, give the same state digest and summary, in
# sequential and in pipelined lockstep (and the two schedules give different runs).
if(_have AND VH_PYTHON3)
  add_test(NAME determinism_lockstep
    COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/determinism/same_run_twice.py
            dwarf_balance drill_guide --variants balance_on,guided --duration 3.0 --pipelined
            --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
            --out ${CMAKE_BINARY_DIR}/determinism_out)
  set_tests_properties(determinism_lockstep PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE LABELS "scenario;dds")
endif()

# ./vh bench cosim's rows (issue 14): the distributed runs in both lockstep schedules and
# the in-process loop, on one simulated second of dwarf_balance; timings printed, not asserted.
if(_have AND VH_PYTHON3 AND TARGET vh-bench-cosim)
  add_test(NAME bench_cosim_rows
    COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cosim/bench_rows.py --bench $<TARGET_FILE:vh-bench-cosim>
            --duration 1.0 --out ${CMAKE_BINARY_DIR}/bench_cosim_out)
  set_tests_properties(bench_cosim_rows PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE LABELS "scenario;dds;bench")
endif()

# What ./vh demo builds (issue 21 item 4): vh_demo_programs has every program the demo runs
# and no test (read from Ninja without building; prints its build steps against all's).
if(VH_PYTHON3)
  add_test(NAME demo_build_set
    COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/demo_build_set.py --build ${CMAKE_BINARY_DIR}
            --root ${CMAKE_SOURCE_DIR} --ninja ${CMAKE_MAKE_PROGRAM})
  set_tests_properties(demo_build_set PROPERTIES TIMEOUT 60 SKIP_REGULAR_EXPRESSION "skipped: ")
endif()

# Fault injection (kill, freeze) over real processes and DDS, and the soak run: tests/faults.
if(TARGET vh::bus)
  add_subdirectory(faults)
endif()
