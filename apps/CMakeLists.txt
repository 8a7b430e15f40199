# Every layer library, for the programs at the top of the stack.
add_library(cdpr_all INTERFACE)
foreach(layer core robot sim vision calib control io runtime)
  if(TARGET cdpr_${layer})
    target_link_libraries(cdpr_all INTERFACE cdpr_${layer})
  endif()
endforeach()

file(GLOB cdpr_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/*.cpp)
add_executable(cdpr ${cdpr_srcs})
target_link_libraries(cdpr PRIVATE cdpr_all CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(cdpr PRIVATE ${CDPR_WARNINGS})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr-servod/CMakeLists.txt)
  add_subdirectory(cdpr-servod)
endif()
