find_package(Ceres REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
cdpr_layer(calib)
target_link_libraries(cdpr_calib PUBLIC cdpr_vision cdpr_robot PRIVATE Ceres::ceres ${OpenCV_LIBS})
target_include_directories(cdpr_calib SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# GCC 12 has no <format>; fmt (already installed with spdlog) gives the same syntax.
find_package(fmt REQUIRED)
target_link_libraries(cdpr_calib PRIVATE fmt::fmt)
