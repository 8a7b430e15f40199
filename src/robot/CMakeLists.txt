cdpr_layer(robot)
target_link_libraries(cdpr_robot PUBLIC cdpr_core Eigen3::Eigen)
