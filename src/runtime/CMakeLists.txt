# Daemon wiring: threads, lock-free queues, systemd notify.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
cdpr_layer(runtime)
target_link_libraries(cdpr_runtime PUBLIC cdpr_io PRIVATE PkgConfig::SYSTEMD)
