# cdpr-servod: the vision-servo daemon (runtime/daemon.hpp), run by systemd on the robot PC.
add_executable(cdpr-servod main.cpp)
cdpr_link_included_layers(cdpr-servod ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(cdpr-servod PRIVATE CLI11::CLI11)
target_compile_options(cdpr-servod PRIVATE ${CDPR_WARNINGS})
target_compile_definitions(cdpr-servod PRIVATE CDPR_VERSION="${PROJECT_VERSION}")
install(TARGETS cdpr-servod RUNTIME DESTINATION bin)
# The unit reads /etc/cdpr-servo/config.yaml: install the documented default there, but never
# over a config the user already has (a reinstall must not undo a robot's settings).
install(CODE "
  set(cfg \"\$ENV{DESTDIR}/etc/cdpr-servo/config.yaml\")
  if(EXISTS \"\${cfg}\")
    message(STATUS \"Keeping existing: \${cfg}\")
  else()
    # file(INSTALL) puts DESTDIR in front by itself.
    file(INSTALL \"${PROJECT_SOURCE_DIR}/config/default.yaml\" DESTINATION /etc/cdpr-servo RENAME config.yaml)
  endif()")
