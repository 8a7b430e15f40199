# Read by ctest after the discovered tests (TEST_INCLUDE_FILES, appended last in
# test/CMakeLists.txt). The two long closed-loop runs on the simulator must not run at the same
# time (each renders 1080p frames besides the daemon's work, and on 2 cores they starve each
# other's simulated board and camera). Their machine-wide lock (test/support/closed_loop_turn.hpp)
# alone would keep a ctest slot blocked, idle, for the whole of the other run; a RESOURCE_LOCK
# tells ctest, which then runs the short tests in that slot meanwhile. The COST starts them
# first on a fresh build tree (no timing history), so the short tests fill the other slot.
set(_cdpr_closed_loop_runs
  "DaemonClosedLoop.CalibrationMakesHomingAndPathsAccurate"
  "UvcDaemon.CalibratedCircleAndSquareWithinTheSimulatorBounds")
foreach(_t IN LISTS _cdpr_closed_loop_runs)
  set_tests_properties("${_t}" PROPERTIES RESOURCE_LOCK cdpr_closed_loop COST 10000)
endforeach()
