# The simulator: scene renderer, simulated grbl controller, robot physics. Uses robot/ and core/.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
cdpr_layer(sim)
target_link_libraries(cdpr_sim PUBLIC cdpr_robot PRIVATE ${OpenCV_LIBS} util)
# The simulated camera encodes its frames with libturbojpeg directly (a reused output buffer).
target_link_libraries(cdpr_sim PRIVATE turbojpeg)
target_include_directories(cdpr_sim SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
