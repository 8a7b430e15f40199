find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
cdpr_layer(vision)
# The public headers need only core; OpenCV (the BGR path's colour conversion) stays inside.
target_link_libraries(cdpr_vision PUBLIC cdpr_core PRIVATE ${OpenCV_LIBS})
target_include_directories(cdpr_vision SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
