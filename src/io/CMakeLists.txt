# Hardware and bus I/O: serial/grbl link, V4L2 camera, frame files, MJPEG decode, LCM.
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
# The libjpeg API (crop and skip scanlines: decode_windows); the same libjpeg-turbo.
pkg_check_modules(LIBJPEG REQUIRED IMPORTED_TARGET libjpeg)
pkg_check_modules(LIBV4L2 REQUIRED IMPORTED_TARGET libv4l2)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
cdpr_layer(io)
# Public headers: MotionLink (control), BgrView (vision), cv::Mat (image_file.hpp).
target_link_libraries(cdpr_io PUBLIC cdpr_control cdpr_vision opencv_core
  PRIVATE PkgConfig::LCM PkgConfig::TURBOJPEG PkgConfig::LIBJPEG PkgConfig::LIBV4L2 ${OpenCV_LIBS})
target_include_directories(cdpr_io SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
if(TARGET cdpr_lcm_types)
  target_link_libraries(cdpr_io PRIVATE cdpr_lcm_types)
endif()
# GCC 12 reports std::regex's own internals as maybe-uninitialized when built with ASan (the
# asan preset); the warning is in libstdc++, not in this file.
set_source_files_properties(lcm_bus.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
