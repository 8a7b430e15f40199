find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per layer folder (test/<layer>/*_test.cpp), linked to that layer's library
# when it exists, else to every layer (integration tests live in test/integration).
file(GLOB test_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${test_dirs})
  if(NOT IS_DIRECTORY ${dir})
    continue()
  endif()
  get_filename_component(layer ${dir} NAME)
  file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*_test.cpp)
  if(NOT srcs)
    continue()
  endif()
  # Shared test helpers: <layer>/*_support.cpp and the program runner (test/run_program.hpp).
  file(GLOB support CONFIGURE_DEPENDS ${dir}/*_support.cpp)
  list(APPEND srcs ${support} ${CMAKE_CURRENT_SOURCE_DIR}/common_run_program.cpp)
  set(exe cdpr_${layer}_tests)
  add_executable(${exe} ${srcs})
  if(TARGET cdpr_${layer})
    target_link_libraries(${exe} PRIVATE cdpr_${layer})
    # Tests may drive the simulator (DESIGN.md: sim/ is used by tests, demo and sim mode).
    if(TARGET cdpr_sim AND NOT layer STREQUAL "sim")
      target_link_libraries(${exe} PRIVATE cdpr_sim)
    endif()
  else()
    target_link_libraries(${exe} PRIVATE cdpr_all)
  endif()
  target_link_libraries(${exe} PRIVATE GTest::gmock GTest::gtest_main)
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${exe} PRIVATE ${CDPR_WARNINGS})
  target_compile_definitions(${exe} PRIVATE
    CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CDPR_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(layer STREQUAL "apps" OR layer STREQUAL "integration")
    add_dependencies(${exe} cdpr)  # these tests run the built programs
    if(TARGET cdpr-servod)
      add_dependencies(${exe} cdpr-servod)
    endif()
  endif()
  gtest_discover_tests(${exe} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

# The blocking motion run (runtime::run_motion) and the calibration worker drive the motion-loop,
# controller and link tests.
foreach(exe cdpr_control_tests cdpr_io_tests)
  if(TARGET ${exe} AND TARGET cdpr_runtime)
    target_link_libraries(${exe} PRIVATE cdpr_runtime)
  endif()
endforeach()

# pipeline_alloc_test interposes pthread_mutex_lock: the shared libraries' calls must reach it.
if(TARGET cdpr_runtime_tests)
  target_link_options(cdpr_runtime_tests PRIVATE -Wl,--export-dynamic-symbol=pthread_mutex_lock)
endif()

# The scene renderer's tests check it against OpenCV itself (cv::projectPoints, JPEG decoding).
if(TARGET cdpr_sim_tests)
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
  target_link_libraries(cdpr_sim_tests PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d)
  target_include_directories(cdpr_sim_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

# Every fuzz target's corpus (fuzz/corpus/<name without fuzz_>/) is replayed with GCC, so the
# inputs fuzzing found keep being checked: one replay binary per target.
file(GLOB fuzz_targets CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/fuzz/fuzz_*.cpp)
foreach(src ${fuzz_targets})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "fuzz_" "" corpus ${name})
  add_executable(replay_${name} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus_replay.cpp)
  target_link_libraries(replay_${name} PRIVATE cdpr_all GTest::gtest_main)
  target_compile_options(replay_${name} PRIVATE ${CDPR_WARNINGS})
  target_compile_definitions(replay_${name} PRIVATE
    CDPR_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/fuzz/corpus/${corpus}" CDPR_FUZZ_NAME="${name}")
  gtest_discover_tests(replay_${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60)
endforeach()
