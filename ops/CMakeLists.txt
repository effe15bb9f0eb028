# Operations: the site configuration and process plan (pure), the supervisor (processes), and the
# executables mocap-launch, mocap-demo and mocap-replay; systemd units.
mocap_library(ops SOURCES src/site_config.cc DEPS mocap::common)

add_library(mocap_supervisor STATIC src/supervisor.cc)
target_link_libraries(mocap_supervisor PUBLIC mocap::ops)
mocap_warnings(mocap_supervisor)

mocap_executable(mocap-launch SOURCES app/mocap_launch.cc DEPS mocap_supervisor mocap::io)
mocap_executable(mocap-demo SOURCES app/mocap_demo.cc
  DEPS mocap_supervisor mocap::wearer_sim mocap::fusion mocap::lcmtypes mocap::io)
