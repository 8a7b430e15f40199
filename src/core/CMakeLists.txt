cdpr_layer(core)
target_link_libraries(cdpr_core PUBLIC yaml-cpp Eigen3::Eigen Threads::Threads)
