# The whole configuration file: every layer's options gathered into one Config for the programs
# (each layer reads its own sections; core's YamlMap is the strict reader).
cdpr_layer(config)
target_link_libraries(cdpr_config PUBLIC cdpr_io cdpr_sim cdpr_scan cdpr_control cdpr_calib cdpr_vision cdpr_robot cdpr_core)
