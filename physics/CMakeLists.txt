# physics: Bullet (double precision) world of the manikin and its scene, and its DDS node.
#
# Bullet: its float64 config file holds paths relative to BULLET_ROOT_DIR, and plain
# find_package(Bullet) silently picks the float32 libraries (TRAPS.md).
find_package(Bullet REQUIRED CONFIG CONFIGS BulletConfig-float64.cmake)
if(NOT TARGET vh_bullet_float64)
  add_library(vh_bullet_float64 INTERFACE)
  target_include_directories(vh_bullet_float64 SYSTEM INTERFACE ${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR})
  target_compile_definitions(vh_bullet_float64 INTERFACE BT_USE_DOUBLE_PRECISION)
  set(_vh_bullet_libs)
  foreach(lib BulletDynamics-float64 BulletCollision-float64 LinearMath-float64)
    find_library(_vh_lib_${lib} NAMES ${lib} PATHS ${BULLET_ROOT_DIR}/${BULLET_LIBRARY_DIRS} NO_DEFAULT_PATH REQUIRED)
    list(APPEND _vh_bullet_libs ${_vh_lib_${lib}})
  endforeach()
  target_link_libraries(vh_bullet_float64 INTERFACE ${_vh_bullet_libs})
endif()

# Core: World, Scene, config, posture hold. Bullet is private (no Bullet in public headers).
add_library(vh_physics src/world.cpp src/joint_limit.cpp src/spherical_chain.cpp src/scene.cpp src/config.cpp src/posture_hold.cpp)
add_library(vh::physics ALIAS vh_physics)
target_include_directories(vh_physics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vh_physics PUBLIC vh::manikin Eigen3::Eigen
                      PRIVATE vh_bullet_float64 yaml-cpp spdlog::spdlog)

vh_test(vh_physics_scene_test SOURCES test/scene_test.cpp LIBS vh::physics TIMEOUT 60)
vh_test(vh_physics_config_test SOURCES test/config_test.cpp LIBS vh::physics TIMEOUT 60)
vh_test(vh_physics_world_test SOURCES test/world_test.cpp LIBS vh::physics vh::alloc_counter
        TIMEOUT 120)
# The same accuracy tests with WorldConfig::spherical_joints on.
vh_test(vh_physics_world_spherical_test SOURCES test/world_test.cpp LIBS vh::physics
        vh::alloc_counter TIMEOUT 120)
target_compile_definitions(vh_physics_world_spherical_test PRIVATE VH_SPHERICAL_JOINTS=1)
# Spherical links: the chain maps, Bullet's conventions, spherical world = revolute world.
vh_test(vh_physics_spherical_test SOURCES test/spherical_test.cpp LIBS vh::physics TIMEOUT 120)
target_include_directories(vh_physics_spherical_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

# Node (DDS edge) and executable: needs the bus.
if(TARGET vh::bus)
  add_library(vh_physics_node src/node.cpp)
  add_library(vh::physics_node ALIAS vh_physics_node)
  target_link_libraries(vh_physics_node PUBLIC vh::physics vh::bus vh::idl PRIVATE spdlog::spdlog)
  add_executable(vh-physics app/main.cpp)
  target_link_libraries(vh-physics PRIVATE vh::physics_node spdlog::spdlog)
  vh_test(vh_physics_node_test SOURCES test/node_test.cpp LIBS vh::physics_node TIMEOUT 120)
endif()

if(VH_WITH_BENCHMARKS)
  find_package(nlohmann_json REQUIRED)
  find_package(CLI11 REQUIRED CONFIG)
  add_executable(vh-bench-physics bench/bench_physics.cpp)
  # MuJoCo's CMake config needs libqhull-dev headers (TRAPS): link -lmujoco directly.
  target_link_libraries(vh-bench-physics PRIVATE vh::physics mujoco nlohmann_json::nlohmann_json CLI11::CLI11
                      spdlog::spdlog)
endif()
