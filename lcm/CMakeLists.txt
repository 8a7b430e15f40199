# LCM message types (package cdpr): C++ headers generated into the build tree at build time
# (INTERFACE target cdpr_lcm_types) and, when a JDK is present, cdpr_lcm_types.jar for lcm-spy.
find_program(LCM_GEN lcm-gen REQUIRED)
file(GLOB lcm_types CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
list(SORT lcm_types)

set(lcm_cpp_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(lcm_headers)
set(lcm_java)
foreach(f ${lcm_types})
  get_filename_component(t ${f} NAME_WE)
  list(APPEND lcm_headers ${lcm_cpp_dir}/cdpr/${t}.hpp)
  list(APPEND lcm_java ${CMAKE_CURRENT_BINARY_DIR}/java/cdpr/${t}.java)
endforeach()

add_custom_command(
  OUTPUT ${lcm_headers}
  COMMAND ${LCM_GEN} --cpp --cpp-hpath ${lcm_cpp_dir} ${lcm_types}
  DEPENDS ${lcm_types}
  COMMENT "lcm-gen: C++ message types"
  VERBATIM)
add_custom_target(cdpr_lcm_cpp DEPENDS ${lcm_headers})

add_library(cdpr_lcm_types INTERFACE)
# SYSTEM: generated code is not held to our warning flags.
target_include_directories(cdpr_lcm_types SYSTEM INTERFACE ${lcm_cpp_dir})
add_dependencies(cdpr_lcm_types cdpr_lcm_cpp)

find_package(Java COMPONENTS Development)
set(LCM_JAR /usr/share/java/lcm.jar)
if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE AND EXISTS ${LCM_JAR})
  set(jar ${CMAKE_CURRENT_BINARY_DIR}/cdpr_lcm_types.jar)
  set(classes ${CMAKE_CURRENT_BINARY_DIR}/classes)
  add_custom_command(
    OUTPUT ${jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_CURRENT_BINARY_DIR}/java ${classes}
    COMMAND ${LCM_GEN} --java --jpath ${CMAKE_CURRENT_BINARY_DIR}/java ${lcm_types}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${classes}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp ${LCM_JAR} -d ${classes} ${lcm_java}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${jar} -C ${classes} .
    DEPENDS ${lcm_types}
    COMMENT "lcm-gen + javac: cdpr_lcm_types.jar"
    VERBATIM)
  add_custom_target(cdpr_lcm_jar ALL DEPENDS ${jar})
  install(FILES ${jar} DESTINATION share/java)
else()
  message(STATUS "No JDK found: cdpr_lcm_types.jar (for lcm-spy) is not built")
endif()
