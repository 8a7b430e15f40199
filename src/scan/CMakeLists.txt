# Profile scanning by laser light-plane sectioning: images and numbers in, profiles and meshes out.
# Uses core/ only, and OpenCV inside (chessboard corners, homography, drawing the report's plots).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
cdpr_layer(scan)
target_link_libraries(cdpr_scan PUBLIC cdpr_core PRIVATE ${OpenCV_LIBS} Threads::Threads)
target_include_directories(cdpr_scan SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
