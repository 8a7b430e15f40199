# Daemon wiring: threads, lock-free queues, systemd notify.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
cdpr_layer(runtime)
target_link_libraries(cdpr_runtime PUBLIC cdpr_config cdpr_io cdpr_sim PRIVATE cdpr_calib PkgConfig::SYSTEMD)
if(TARGET cdpr_lcm_types)
  target_link_libraries(cdpr_runtime PRIVATE cdpr_lcm_types)  # the daemon's LCM messages
endif()
# The systemd unit (issue 6) and the lcm-spy launcher (installed under a name that does not
# shadow Debian's broken /usr/bin/lcm-spy).
install(FILES ${PROJECT_SOURCE_DIR}/config/cdpr-servod.service DESTINATION lib/systemd/system)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/scripts/lcm-spy DESTINATION bin RENAME cdpr-lcm-spy)
