# Operations: the site configuration and process plan (pure), the supervisor (processes), and the
# executables mocap-launch, mocap-demo and mocap-replay; systemd units.
mocap_library(ops SOURCES src/site_config.cc DEPS mocap::common)

add_library(mocap_supervisor STATIC src/supervisor.cc)
target_link_libraries(mocap_supervisor PUBLIC mocap::ops PRIVATE mocap::io)
mocap_warnings(mocap_supervisor)

mocap_executable(mocap-launch SOURCES app/mocap_launch.cc DEPS mocap_supervisor mocap::io)
mocap_executable(mocap-record SOURCES app/mocap_record.cc DEPS mocap::io mocap::common mocap::lcmtypes)
mocap_executable(mocap-demo SOURCES app/mocap_demo.cc
  DEPS mocap_supervisor mocap::wearer_sim mocap::fusion mocap::lcmtypes mocap::io)

# systemd template units, with the installed executables' paths (cmake --install puts them in
# <prefix>/lib/systemd/system; set MOCAP_SYSTEMD_UNIT_DIR to change that). ExecStart names the
# configured prefix: configure with -DCMAKE_INSTALL_PREFIX=... rather than cmake --install --prefix.
set(MOCAP_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING "where the systemd units are installed (relative: under the prefix)")
foreach(unit mocap-sensord@ mocap-positiond@ mocap-fusiond@ mocap-launch@)
  configure_file(systemd/${unit}.service.in ${CMAKE_CURRENT_BINARY_DIR}/systemd/${unit}.service @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/systemd/${unit}.service DESTINATION ${MOCAP_SYSTEMD_UNIT_DIR})
endforeach()
install(DIRECTORY examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mocap/examples)

# Offline replay: the fusion node and the sensor daemon's calibrator, driven by a log's clock.
add_library(mocap_replay STATIC src/replay.cc src/sim_session.cc)
target_link_libraries(mocap_replay PUBLIC mocap::ops mocap_fusiond_lib mocap_sensord_lib mocap::io mocap::lcmtypes)
mocap_warnings(mocap_replay)
mocap_executable(mocap-replay SOURCES app/mocap_replay.cc DEPS mocap_replay mocap_supervisor mocap::io)
