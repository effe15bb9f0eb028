mocap_lcm_cpp(TARGET mocap_lcmtypes PACKAGE mocap FILES
  mocap/marg_sample_t.lcm
  mocap/marg_raw_sample_t.lcm
  mocap/sensor_health_t.lcm
  mocap/segment_orientation_t.lcm
  mocap/body_posture_t.lcm
  mocap/root_fix_t.lcm
  mocap/command_t.lcm
  mocap/command_ack_t.lcm
  mocap/wearer_health_t.lcm
  mocap/node_status_t.lcm)
add_library(mocap::lcmtypes ALIAS mocap_lcmtypes)
set_target_properties(mocap_lcmtypes PROPERTIES EXPORT_NAME lcmtypes)
install(TARGETS mocap_lcmtypes EXPORT mocapTargets)
install(DIRECTORY mocap/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mocap/lcmtypes FILES_MATCHING PATTERN "*.lcm")
