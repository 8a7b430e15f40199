find_package(benchmark REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
# One benchmark binary per bench/*_bench.cpp; each measures the project and its baseline.
# A bench links the layers it includes (read from its #include "cdpr/<layer>/..." lines), so a
# change in one layer relinks only the benches that use it.
file(GLOB benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(src ${benches})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  cdpr_link_included_layers(${name} ${src})
  target_link_libraries(${name} PRIVATE benchmark::benchmark benchmark::benchmark_main ${OpenCV_LIBS})
  target_include_directories(${name} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  if(TARGET cdpr_lcm_types)
    target_link_libraries(${name} PRIVATE cdpr_lcm_types)  # benches encode the daemon's messages
  endif()
  target_compile_options(${name} PRIVATE ${CDPR_WARNINGS})
  target_compile_definitions(${name} PRIVATE CDPR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
