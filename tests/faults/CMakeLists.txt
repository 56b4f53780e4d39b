# Fault injection and the soak run (tests/faults/README.md): real processes over real Fast
# DDS in real time. vh-fault-watch is the observer; faults.py injects the faults.
find_package(CLI11 REQUIRED CONFIG)
add_executable(vh-fault-watch watch.cpp)
target_link_libraries(vh-fault-watch PRIVATE vh::bus spdlog::spdlog CLI11::CLI11)
# The machine-stall probe of the soak run (an idle 1 kHz thread per CPU, steal time).
find_package(nlohmann_json REQUIRED)
add_executable(vh-machine-probe machine_probe.cpp)
target_link_libraries(vh-machine-probe PRIVATE vh::bus CLI11::CLI11 nlohmann_json::nlohmann_json)

find_program(VH_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
# The soak's stall correlation (stalls.py) against hand-computed cases.
add_test(NAME soak_stalls_unit COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/stalls_test.py)
set_tests_properties(soak_stalls_unit PROPERTIES TIMEOUT 30 LABELS "faults;soak")

# The haptics bridge under faults (haptics_faults.py): inside the vcan harness (user-mode
# Linux), its peer killed and frozen, the bridge itself killed and restarted; asserted on
# the CAN frames on the bus (candump). vh-fault-haptics-feed is the peer.
add_executable(vh-fault-haptics-feed haptics_feed.cpp)
target_link_libraries(vh-fault-haptics-feed PRIVATE vh::bus CLI11::CLI11)
if(TARGET vh-haptics-bridge AND TARGET vh-exo-sim)
  add_test(NAME faults_haptics
    COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/haptics_faults.py
            --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(faults_haptics PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE LABELS "faults;haptics;vcan;dds"
                       SKIP_REGULAR_EXPRESSION "skipped: the guest is too slow")
endif()
set(_needed vh-physics vh-controller vh-mocap-gateway vh-manikin)
foreach(t IN LISTS _needed)
  if(NOT TARGET ${t})
    return()
  endif()
endforeach()
# One test per faulted service, each well under a minute: 5 kill/restart trials, then one
# 2 s freeze. Realtime services on 2 cores: one at a time. The interop set (UDP loopback):
# over local's shared memory, Fast DDS 2.9 stalls the surviving writers for 0.5-7 s after
# a SIGKILL and can leave a restarted peer unreachable (README.md here).
foreach(s IN ITEMS physics controller mocap_gateway)
  add_test(NAME faults_${s}
    COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/faults.py kill:${s} freeze:${s}
            --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(faults_${s} PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE LABELS "faults;dds;realtime")
endforeach()
# The same kill/restart through DDS-Security (secure-udp): re-authentication after a restart.
add_test(NAME faults_controller_secure
  COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/faults.py kill:controller --trials 2 --qos-set secure-udp
          --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(faults_controller_secure PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE LABELS "faults;dds;realtime;security")

# A live Xsens MVN stream (vh-mocap-send) that stops for 2 s and resumes.
if(TARGET vh-mocap-send)
  add_test(NAME faults_mvn_stream
    COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/faults.py mvn:stop
            --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(faults_mvn_stream PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE LABELS "faults;dds;realtime")
endif()
# Multihost: the controller's network namespace loses its link for 2 s (root, ip netns).
add_test(NAME faults_link_down
  COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/faults.py link:controller
          --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(faults_link_down PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE LABELS "faults;dds;realtime"
                     SKIP_REGULAR_EXPRESSION "skipped: network namespaces")
# The secure set over UDP across two network namespaces (initial peers, no discovery
# server): the services stream; outsiders without identity, with another CA's identity
# and with read-only permissions get nothing and change nothing (root, ip netns).
if(TARGET vh-bus-peer)
  add_test(NAME secure_multihost
    COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/secure_multihost.py
            --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(secure_multihost PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE
                       LABELS "faults;dds;realtime;security;multihost"
                       SKIP_REGULAR_EXPRESSION "skipped: network namespaces")
endif()
# A one-minute soak: no memory growth over 1 MB, no LCP failure, health to the end (the
# deadline bound needs a quiet machine: ./vh soak --minutes 30 --check-deadlines).
add_test(NAME soak_short
  COMMAND ${VH_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/soak.py --minutes 1 --warmup-s 10 --check
          --root ${CMAKE_SOURCE_DIR} --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(soak_short PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE LABELS "faults;dds;realtime;soak")
