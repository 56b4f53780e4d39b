# Test helper: a second process for the cross-process tests (and the launcher tests).
add_executable(vh-bus-peer peer.cpp)
target_link_libraries(vh-bus-peer PRIVATE vh::bus spdlog::spdlog)

vh_test(bus_test SOURCES bus_test.cpp LIBS vh::bus vh::alloc_counter TIMEOUT 120)
# The one test translation unit with Fast DDS headers: a raw writer that bypasses the bus.
vh_test(dds_test SOURCES dds_test.cpp LIBS vh::bus fastrtps fastcdr TIMEOUT 120)
vh_test(dds_process_test SOURCES dds_process_test.cpp LIBS vh::bus vh::alloc_counter TIMEOUT 240)
add_dependencies(dds_process_test vh-bus-peer)
# Alone: Kill9LeavesNothingThatBreaksTheNextRun counts the /dev/shm segments that appear
# while it runs as its killed peers' and checks the cleaner removes them; a DDS test running
# beside it (ctest -j2) adds live segments that the cleaner rightly keeps (a CI failure).
set_tests_properties(dds_process_test PROPERTIES RUN_SERIAL TRUE)
vh_test(dds_udp_test SOURCES dds_udp_test.cpp LIBS vh::bus vh::alloc_counter TIMEOUT 60)
add_dependencies(dds_udp_test vh-bus-peer)
vh_test(bus_helpers_test SOURCES helpers_test.cpp LIBS vh::bus vh::alloc_counter TIMEOUT 60)
vh_test(qos_files_test SOURCES qos_files_test.cpp LIBS vh::bus TIMEOUT 30)
vh_test(bus_digest_test SOURCES digest_test.cpp LIBS vh::bus vh::alloc_counter TIMEOUT 30)
# The DDS-Security sets (secure, secure-udp) with material from deploy/security/vh_security.py.
vh_test(secure_test SOURCES secure_test.cpp LIBS vh::bus TIMEOUT 240)
add_dependencies(secure_test vh-bus-peer)
# Another vendor reads the interop set: Cyclone DDS with its own types of idl/vh.idl
# (vh::idl_cyclone) against vh-physics, by the vh names and by the ROS 2 names (naming ros2).
vh_test(cyclone_test SOURCES cyclone_test.cpp LIBS vh::idl_cyclone TIMEOUT 120)
add_dependencies(cyclone_test vh-physics vh-bus-peer)
