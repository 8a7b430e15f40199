# Every layer library, for the programs at the top of the stack.
add_library(cdpr_all INTERFACE)
foreach(layer core robot sim vision calib control io config eval runtime)
  if(TARGET cdpr_${layer})
    target_link_libraries(cdpr_all INTERFACE cdpr_${layer})
  endif()
endforeach()

file(GLOB cdpr_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/*.cpp)
add_executable(cdpr ${cdpr_srcs})
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
target_link_libraries(cdpr PRIVATE cdpr_all CLI11::CLI11 nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(cdpr SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
if(TARGET cdpr_lcm_types)
  target_link_libraries(cdpr PRIVATE cdpr_lcm_types)  # cdpr ctl speaks the daemon's messages
endif()
target_compile_options(cdpr PRIVATE ${CDPR_WARNINGS})
# `--version` prints the project's version; only main.cpp needs it (the other files keep their
# compile flags, so their objects stay cached).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cdpr/main.cpp PROPERTIES
  COMPILE_DEFINITIONS CDPR_VERSION="${PROJECT_VERSION}")

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr-servod/CMakeLists.txt)
  add_subdirectory(cdpr-servod)
endif()
