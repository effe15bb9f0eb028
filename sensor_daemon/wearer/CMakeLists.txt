# mocap::wearer_sim: a whole simulated wearer (reference pose, then a walk or run cut from a CMU
# clip and steered along a path) shared by the simulated sensors, the simulated positioning and the
# demo's scoring. Pure: no I/O, no clock, no LCM.
mocap_library(wearer_sim SOURCES src/simulated_wearer.cc DEPS mocap::sensor mocap::fusion)
