# Every layer library, for the programs at the top of the stack.
add_library(cdpr_all INTERFACE)
foreach(layer core robot sim vision scan calib control io config eval runtime)
  if(TARGET cdpr_${layer})
    target_link_libraries(cdpr_all INTERFACE cdpr_${layer})
  endif()
endforeach()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
# Files the tests compile in as well (test/CMakeLists.txt): `cdpr camera` with the command
# plumbing (the camera tests) and `cdpr view`'s model (the apps tests). Compiled once, as
# object libraries both link.
add_library(cdpr_camera_command OBJECT cdpr/cmd_camera.cpp cdpr/command.cpp)
target_link_libraries(cdpr_camera_command PUBLIC cdpr_config cdpr_io CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(cdpr_camera_command PRIVATE ${CDPR_WARNINGS})
add_library(cdpr_view_model OBJECT cdpr/view_model.cpp)
target_link_libraries(cdpr_view_model PUBLIC cdpr_vision nlohmann_json::nlohmann_json)
if(TARGET cdpr_lcm_types)
  target_link_libraries(cdpr_view_model PUBLIC cdpr_lcm_types)
endif()
target_compile_options(cdpr_view_model PRIVATE ${CDPR_WARNINGS})

file(GLOB cdpr_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/*.cpp)
list(REMOVE_ITEM cdpr_srcs ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/cmd_camera.cpp ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/command.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/cdpr/view_model.cpp)
add_executable(cdpr ${cdpr_srcs})
target_link_libraries(cdpr PRIVATE cdpr_camera_command cdpr_view_model)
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

# Every command file includes CLI11 and nlohmann/json, both header-only: CLI11 2.1 compiles
# the App and Option code it uses into each file (about 6 s of CPU per file on its own). Files
# compiled in batches (unity build) pay that once per batch; two batches keep 2 cores busy.
# main.cpp has its own definition (above) and stays a file of its own.
set_target_properties(cdpr PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/cdpr/main.cpp ${view_page_cpp} PROPERTIES
  SKIP_UNITY_BUILD_INCLUSION ON)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cdpr-servod/CMakeLists.txt)
  add_subdirectory(cdpr-servod)
endif()
