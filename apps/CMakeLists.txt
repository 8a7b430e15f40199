# Every layer library, for the programs at the top of the stack.
add_library(cdpr_all INTERFACE)
foreach(layer core robot sim vision scan calib control io config eval runtime)
  if(TARGET cdpr_${layer})
    target_link_libraries(cdpr_all INTERFACE cdpr_${layer})
  endif()
endforeach()

file(GLOB cdpr_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/*.cpp)
add_executable(cdpr ${cdpr_srcs})
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
target_link_libraries(cdpr PRIVATE cdpr_all CLI11::CLI11 nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(cdpr SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
if(TARGET cdpr_lcm_types)
  target_link_libraries(cdpr PRIVATE cdpr_lcm_types)  # cdpr ctl speaks the daemon's messages
endif()
target_compile_options(cdpr PRIVATE ${CDPR_WARNINGS})
# `cdpr view`: cpp-httplib serves the page, which is compiled in (apps/cdpr/view_page.html).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(cdpr PRIVATE PkgConfig::HTTPLIB)
set(view_page_cpp ${CMAKE_CURRENT_BINARY_DIR}/view_page.cpp)
add_custom_command(
  OUTPUT ${view_page_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/cdpr/view_page.html -DOUT=${view_page_cpp}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/embed_page.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/view_page.html ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/embed_page.cmake
  COMMENT "Embedding the cdpr view page"
  VERBATIM)
target_sources(cdpr PRIVATE ${view_page_cpp})
# `--version` prints the project's version; only main.cpp needs it (the other files keep their
# compile flags, so their objects stay cached).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cdpr/main.cpp PROPERTIES
  COMPILE_DEFINITIONS CDPR_VERSION="${PROJECT_VERSION}")

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr-servod/CMakeLists.txt)
  add_subdirectory(cdpr-servod)
endif()
