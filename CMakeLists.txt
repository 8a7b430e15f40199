cmake_minimum_required(VERSION 3.25)
project(cdpr_servo VERSION 0.1.0 LANGUAGES CXX)

# House rules (DESIGN.md): C++23 on GCC 12, warnings as errors, one library per layer.
set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CDPR_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CDPR_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(CDPR_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)

set(CDPR_WARNINGS -Wall -Wextra -Wshadow -Wconversion -Wno-sign-conversion -Werror)
# Third-party headers are included as SYSTEM so their warnings never fail our build.

if(CDPR_BUILD_FUZZ)
  # The fuzz build (fuzz/CMakeLists.txt): every library instrumented for coverage and checked by
  # ASan+UBSan. Clang's own warnings differ from GCC's; the GCC builds keep -Werror.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  list(APPEND CDPR_WARNINGS -Wno-error)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 19)
    # Clang 16-18 compile libstdc++ 12's <expected> but advertise concepts as 201907L, for
    # which libstdc++ hides std::expected (Result); clang 14 cannot compile it at all.
    add_compile_options(-D__cpp_concepts=202002L -Wno-macro-redefined)
  endif()
endif()

find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Helper: one library per layer, sources globbed so adding a module needs no CMake edit.
function(cdpr_layer name)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(NOT srcs)  # a layer whose first module is still to come
    set(srcs ${CMAKE_CURRENT_BINARY_DIR}/empty_layer.cpp)
    file(WRITE ${srcs} "// no modules yet\n")
  endif()
  add_library(cdpr_${name} STATIC ${srcs})
  target_include_directories(cdpr_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_compile_options(cdpr_${name} PRIVATE ${CDPR_WARNINGS})
endfunction()

# Helper for programs outside the layers (tests, benches, fuzz replays): links the layer
# libraries their sources include (#include "cdpr/<layer>/..."), so links follow includes and a
# change in one layer relinks only what uses it. The sources are configure dependencies: a new
# include re-runs CMake and the link follows.
function(cdpr_link_included_layers target)
  set(layers "")
  foreach(src ${ARGN})
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${src})
    file(STRINGS ${src} includes REGEX "^#include \"cdpr/[a-z_]+/")
    foreach(line ${includes})
      string(REGEX REPLACE "^#include \"cdpr/([a-z_]+)/.*" "\\1" layer "${line}")
      list(APPEND layers ${layer})
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES layers)
  foreach(layer ${layers})
    if(TARGET cdpr_${layer})
      target_link_libraries(${target} PRIVATE cdpr_${layer})
    endif()
  endforeach()
endfunction()

if(EXISTS ${PROJECT_SOURCE_DIR}/lcm/CMakeLists.txt)
  add_subdirectory(lcm)  # generated LCM message types (C++ and Java)
endif()
add_subdirectory(src/core)
add_subdirectory(src/robot)
foreach(layer sim vision scan calib control io config eval runtime)
  if(EXISTS ${PROJECT_SOURCE_DIR}/src/${layer}/CMakeLists.txt)
    add_subdirectory(src/${layer})
  endif()
endforeach()
add_subdirectory(apps)

if(CDPR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(CDPR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(CDPR_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()

# Installation and the Debian package (scripts/package).
include(cmake/packaging.cmake)
