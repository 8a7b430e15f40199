# Daemon wiring: threads, lock-free queues, systemd notify.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
cdpr_layer(runtime)
target_link_libraries(cdpr_runtime PUBLIC cdpr_config cdpr_io cdpr_sim PRIVATE cdpr_calib PkgConfig::SYSTEMD)
if(TARGET cdpr_lcm_types)
  target_link_libraries(cdpr_runtime PRIVATE cdpr_lcm_types)  # the daemon's LCM messages
endif()
# The systemd unit and the lcm-spy launcher are installed by cmake/packaging.cmake.
