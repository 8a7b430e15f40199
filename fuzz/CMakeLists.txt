# libFuzzer targets (clang): cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCDPR_BUILD_FUZZ=ON
#   -DCDPR_BUILD_TESTS=OFF -DCDPR_BUILD_BENCH=OFF && cmake --build build-fuzz --target fuzz_config
#   build-fuzz/fuzz/fuzz_config fuzz/corpus/config -max_total_time=60
# Each target's corpus is also replayed by the GCC test suite (test/fuzz), so regressions fail CI.
file(GLOB targets CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${targets})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE cdpr_core)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
