# mocap::sensor: the MARG simulator, error model, motion sources (BVH), calibration model and
# fits, the serial line protocol. Pure: no I/O, no clock, no LCM.
mocap_library(sensor SOURCES
  src/error_model.cc
  src/bvh.cc
  src/motion.cc
  src/simulator.cc
  src/calibration.cc
  src/calibration_fit.cc
  src/line_protocol.cc
  src/calibration_procedure.cc
  src/mag_flip_detector.cc
  DEPS mocap::common
  PRIVATE_DEPS Eigen3::Eigen)
