# Daemon wiring: threads, lock-free queues, systemd notify.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
cdpr_layer(runtime)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
target_link_libraries(cdpr_runtime PUBLIC cdpr_config cdpr_io cdpr_sim cdpr_scan
  PRIVATE cdpr_calib PkgConfig::SYSTEMD opencv_imgproc opencv_imgcodecs opencv_videoio)
if(TARGET cdpr_lcm_types)
  target_link_libraries(cdpr_runtime PRIVATE cdpr_lcm_types)  # the daemon's LCM messages
endif()
# The systemd unit and the lcm-spy launcher are installed by cmake/packaging.cmake.
