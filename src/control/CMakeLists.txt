cdpr_layer(control)
target_link_libraries(cdpr_control PUBLIC cdpr_calib cdpr_robot)
