# controller: passive task-space control, priorities, virtual guides and the balance LCP.
# vh_controller is the pure core (Eigen + vh::manikin); vh_controller_node is the DDS edge.
add_library(vh_controller
  src/lcp.cpp src/support.cpp src/linalg.cpp src/task_space.cpp src/config.cpp
  src/controller.cpp src/contacts.cpp src/stepping.cpp)
add_library(vh::controller ALIAS vh_controller)
target_include_directories(vh_controller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vh_controller PUBLIC Eigen3::Eigen vh::manikin PRIVATE yaml-cpp)

vh_test(controller_lcp_test SOURCES test/lcp_test.cpp LIBS vh::controller vh::alloc_counter
        LABELS controller TIMEOUT 120)
vh_test(controller_math_test SOURCES test/math_test.cpp LIBS vh::controller vh::alloc_counter
        LABELS controller TIMEOUT 120)
vh_test(controller_test SOURCES test/controller_test.cpp LIBS vh::controller vh::alloc_counter
        LABELS controller TIMEOUT 300)
# The LCP's contact-wrench and joint-limit rows against a dense KKT oracle; their config keys.
vh_test(controller_lcp_rows_test SOURCES test/lcp_rows_test.cpp LIBS vh::controller
        LABELS controller TIMEOUT 60)
# Stepping: the phase machine in simulated time, the capture point against the linear
# inverted pendulum in closed form, the placement rule's limits, the actor contact estimate.
vh_test(controller_stepping_test SOURCES test/stepping_test.cpp LIBS vh::controller
        LABELS controller TIMEOUT 60)
# The same core compiled with EIGEN_RUNTIME_NO_MALLOC: Eigen itself asserts that Step()
# never allocates (complements the operator-new counter of vh::alloc_counter).
add_library(vh_controller_nomalloc STATIC
  src/lcp.cpp src/support.cpp src/linalg.cpp src/task_space.cpp src/config.cpp
  src/controller.cpp src/contacts.cpp src/stepping.cpp)
target_include_directories(vh_controller_nomalloc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(vh_controller_nomalloc PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(vh_controller_nomalloc PRIVATE -UNDEBUG)  # keep eigen_assert active
target_link_libraries(vh_controller_nomalloc PUBLIC Eigen3::Eigen vh::manikin PRIVATE yaml-cpp)
vh_test(controller_nomalloc_test SOURCES test/nomalloc_test.cpp
        LIBS vh_controller_nomalloc vh::alloc_counter LABELS controller TIMEOUT 60)
target_compile_options(controller_nomalloc_test PRIVATE -UNDEBUG)

# Node (DDS edge), executable and benchmark.
if(TARGET vh::bus)
  add_library(vh_controller_node src/node.cpp)
  add_library(vh::controller_node ALIAS vh_controller_node)
  target_link_libraries(vh_controller_node PUBLIC vh::controller vh::bus vh::idl PRIVATE yaml-cpp)
  add_executable(vh-controller app/main.cpp)
  target_link_libraries(vh-controller PRIVATE vh::controller_node spdlog::spdlog)
  vh_test(controller_node_test SOURCES test/node_test.cpp LIBS vh::controller_node vh::idl
          LABELS controller TIMEOUT 120)
endif()

if(VH_WITH_BENCHMARKS)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(nlohmann_json REQUIRED)
  add_executable(vh-bench-controller bench/bench_controller.cpp)
  # vh::physics: the physics step of the same manikin, timed in the same run.
  target_link_libraries(vh-bench-controller PRIVATE vh::controller vh::physics CLI11::CLI11
                        nlohmann_json::nlohmann_json)
endif()
