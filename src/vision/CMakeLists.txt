find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
cdpr_layer(vision)
target_link_libraries(cdpr_vision PUBLIC cdpr_robot ${OpenCV_LIBS})
target_include_directories(cdpr_vision SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# Native YCbCr planes from JPEG files (the fast path on recorded frames), no colour conversion.
target_link_libraries(cdpr_vision PRIVATE turbojpeg)
# The frame-set evaluation reads truth.jsonl.
target_link_libraries(cdpr_vision PRIVATE nlohmann_json::nlohmann_json)
