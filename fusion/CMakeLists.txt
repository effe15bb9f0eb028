# mocap::fusion: attitude filters (and later the body model). Pure: no I/O, no clock, no LCM.
mocap_library(fusion SOURCES
  src/earth_frame.cc
  src/gauss_newton_filter.cc
  src/attitude_estimator.cc
  src/attitude_params_table.cc
  src/orientation_filter.cc
  src/orientation_error.cc
  src/body_model.cc
  DEPS mocap::common
  PRIVATE_DEPS Eigen3::Eigen)

add_subdirectory(tools)
