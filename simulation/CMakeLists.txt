# mocap::simulation: a whole simulated wearer (reference pose, then a walk or run cut from a CMU
# clip and steered along a path) shared by the simulated sensors, the simulated positioning and the
# demo's scoring. Pure: no I/O, no clock, no LCM. Above mocap::sensor (clips, motions) and
# mocap::body (the body model it fits to a clip).
mocap_library(simulation SOURCES src/simulated_wearer.cc src/stress_suite.cc DEPS mocap::sensor mocap::body)
