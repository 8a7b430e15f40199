# Accuracy of the detector on recorded frame sets (truth.jsonl): frames read through the camera's
# own decoder, intrinsics from the camera file. Tools and tests only, never the daemon.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
cdpr_layer(eval)
target_link_libraries(cdpr_eval PUBLIC cdpr_core
  PRIVATE cdpr_config cdpr_vision cdpr_io cdpr_calib nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_include_directories(cdpr_eval SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
