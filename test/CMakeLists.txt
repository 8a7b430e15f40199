find_package(GTest REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
include(GoogleTest)

# The program runner every test binary shares (test/run_program.hpp), compiled once.
add_library(cdpr_test_common STATIC ${CMAKE_CURRENT_SOURCE_DIR}/common_run_program.cpp)
target_link_libraries(cdpr_test_common PUBLIC GTest::gtest)
target_include_directories(cdpr_test_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(cdpr_test_common PRIVATE ${CDPR_WARNINGS})
target_compile_definitions(cdpr_test_common PRIVATE
  CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CDPR_BINARY_DIR="${PROJECT_BINARY_DIR}")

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
  # Shared test helpers: <layer>/*_support.cpp (the program runner: cdpr_test_common).
  file(GLOB support CONFIGURE_DEPENDS ${dir}/*_support.cpp)
  list(APPEND srcs ${support})
  set(exe cdpr_${layer}_tests)
  add_executable(${exe} ${srcs})
  # The layer's own library and every layer its tests include (the simulator, the frame
  # evaluation, the camera's decoder), nothing else.
  if(TARGET cdpr_${layer})
    target_link_libraries(${exe} PRIVATE cdpr_${layer})
  endif()
  file(GLOB headers CONFIGURE_DEPENDS ${dir}/*.hpp)
  cdpr_link_included_layers(${exe} ${srcs} ${headers})
  # Tests make and check images with OpenCV itself (cv::projectPoints, JPEG coding) and speak
  # the daemon's LCM messages.
  target_link_libraries(${exe} PRIVATE cdpr_test_common GTest::gmock GTest::gtest_main ${OpenCV_LIBS})
  target_include_directories(${exe} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  if(TARGET cdpr_lcm_types)
    target_link_libraries(${exe} PRIVATE cdpr_lcm_types)
  endif()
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
  gtest_discover_tests(${exe} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${layer})
endforeach()

# After every discovered test: the long closed-loop runs' schedule (see the file).
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/ctest_schedule.cmake)

# The emulated UVC webcam (test/support/fake_uvc): its system-call wrappers are linked whole
# into the camera tests (test/uvc), so the V4L2 code in cdpr_io calls them instead of libc's.
file(GLOB fake_uvc_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/fake_uvc/*.cpp)
add_library(cdpr_fake_uvc STATIC ${fake_uvc_srcs})
target_include_directories(cdpr_fake_uvc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_options(cdpr_fake_uvc PRIVATE ${CDPR_WARNINGS})
target_link_libraries(cdpr_fake_uvc PUBLIC turbojpeg ${CMAKE_DL_LIBS} Threads::Threads)
if(TARGET cdpr_uvc_tests)
  target_link_libraries(cdpr_uvc_tests PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,cdpr_fake_uvc>")
  target_include_directories(cdpr_uvc_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  # The tests fill V4L2 structs with designated initializers; GCC 12 still warns about the
  # members left out (GCC bug 96868), which the language zero-initialises.
  target_compile_options(cdpr_uvc_tests PRIVATE -Wno-missing-field-initializers)
  # `cdpr camera` runs in-process against the emulated camera: the command's own source.
  # (compiled once for both: apps/CMakeLists.txt)
  target_link_libraries(cdpr_uvc_tests PRIVATE cdpr_camera_command)
  target_include_directories(cdpr_uvc_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps/cdpr)
endif()

# config_docs_test reads config/default.yaml itself (the program under test reads it strictly);
# view_model_test tests `cdpr view`'s model in-process, from its own source.
if(TARGET cdpr_apps_tests)
  target_link_libraries(cdpr_apps_tests PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
  target_link_libraries(cdpr_apps_tests PRIVATE cdpr_view_model)  # compiled once for both
  target_include_directories(cdpr_apps_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps/cdpr)
endif()
# GCC 12 reports std::regex's own internals as maybe-uninitialized when built with ASan (the
# asan preset; as for src/io/lcm_bus.cpp): the warning is in libstdc++, not in these files.
set_source_files_properties(apps/config_docs_test.cpp apps/version_cli_test.cpp integration/view_browser_test.cpp
                            PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)

# The Debian package, built from this build tree and unpacked (test/package/check_package.sh;
# skipped with a message when dpkg-deb, lintian or systemd-analyze is missing).
add_test(NAME package_deb COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/check_package.sh ${PROJECT_BINARY_DIR})
set_tests_properties(package_deb PROPERTIES LABELS package SKIP_RETURN_CODE 77 TIMEOUT 300)

# pipeline_alloc_test interposes pthread_mutex_lock: the shared libraries' calls must reach it.
if(TARGET cdpr_runtime_tests)
  target_link_options(cdpr_runtime_tests PRIVATE -Wl,--export-dynamic-symbol=pthread_mutex_lock)
endif()

# Every fuzz target's corpus (fuzz/corpus/<name without fuzz_>/) is replayed with GCC, so the
# inputs fuzzing found keep being checked: one replay binary per target.
file(GLOB fuzz_targets CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/fuzz/fuzz_*.cpp)
foreach(src ${fuzz_targets})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "fuzz_" "" corpus ${name})
  add_executable(replay_${name} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus_replay.cpp)
  cdpr_link_included_layers(replay_${name} ${src})
  target_link_libraries(replay_${name} PRIVATE GTest::gtest_main ${OpenCV_LIBS})
  target_compile_options(replay_${name} PRIVATE ${CDPR_WARNINGS})
  target_compile_definitions(replay_${name} PRIVATE
    CDPR_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/fuzz/corpus/${corpus}" CDPR_FUZZ_NAME="${name}")
  gtest_discover_tests(replay_${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60)
endforeach()
foreach(name replay_fuzz_lcm_command replay_fuzz_csv)  # the message types, in io's headers
  if(TARGET ${name})
    target_link_libraries(${name} PRIVATE cdpr_lcm_types)
  endif()
endforeach()
