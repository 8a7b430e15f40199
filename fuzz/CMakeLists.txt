# libFuzzer targets (clang 16: Debian's clang-16 and libclang-rt-16-dev):
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-16 -DCDPR_BUILD_FUZZ=ON \
#     -DCDPR_BUILD_TESTS=OFF -DCDPR_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo
#   cmake --build build-fuzz --target fuzz_image -j2
#   build-fuzz/fuzz/fuzz_config fuzz/corpus/config -max_total_time=60
#   (fuzz_grbl, fuzz_lcm_command, fuzz_csv, fuzz_mjpeg alike: new inputs to a scratch directory
#   first, then the corpus fuzz/corpus/<name without fuzz_>)
#   nice build-fuzz/fuzz/fuzz_image -max_total_time=1800 -rss_limit_mb=4096 -dict=fuzz/image.dict \
#     /tmp/image-corpus fuzz/corpus/image   (new inputs go to the first, scratch directory)
# With CDPR_BUILD_FUZZ every library is built with coverage and ASan+UBSan (top-level
# CMakeLists.txt), so the fuzzer sees into the code under test, not only into the target.
# Each target's corpus is also replayed by the GCC test suite (test/fuzz), so regressions fail CI.
file(GLOB targets CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${targets})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE cdpr_core)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
# Each target builds the sources of the code it fuzzes into itself (as fuzz_image does), so the
# fuzz build needs no layer library above core (and none of calib's Ceres or the daemon).
set(fuzz_grbl_sources io/grbl_protocol)
set(fuzz_mjpeg_sources io/mjpeg_decoder io/mjpeg_windows io/jpeg_planes io/frame_pool)
set(fuzz_csv_sources calib/samples_csv control/path_csv io/command_client io/lcm_bus)
set(fuzz_lcm_command_sources io/lcm_bus control/controller_commands control/path control/path_csv)
foreach(name fuzz_grbl fuzz_mjpeg fuzz_csv fuzz_lcm_command)
  if(TARGET ${name})
    foreach(f ${${name}_sources})
      target_sources(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src/${f}.cpp)
    endforeach()
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src/io)
    target_include_directories(${name} SYSTEM PRIVATE /usr/include/eigen3)
    target_link_libraries(${name} PRIVATE cdpr_lcm_types lcm turbojpeg jpeg fmt)
  endif()
endforeach()
if(TARGET fuzz_config)
  target_link_libraries(fuzz_config PRIVATE cdpr_config)  # the whole file's reader
endif()

# The image target builds the io sources that read image files into itself, so the fuzz build
# needs only core, robot and vision (not the serial, LCM and grbl parts of io and their layers).
if(TARGET fuzz_image)
  foreach(f image_file jpeg_planes mjpeg_decoder mjpeg_windows frame_pool frame_files yuv)
    target_sources(fuzz_image PRIVATE ${PROJECT_SOURCE_DIR}/src/io/${f}.cpp)
  endforeach()
  find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
  target_link_libraries(fuzz_image PRIVATE cdpr_vision turbojpeg jpeg ${OpenCV_LIBS})
  target_include_directories(fuzz_image SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
