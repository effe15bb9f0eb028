# Operations: the site configuration and process plan (pure), the supervisor (processes), and the
# executables mocap-launch, mocap-demo and mocap-replay; systemd units.
mocap_library(ops SOURCES src/site_config.cc DEPS mocap::common)

add_library(mocap_supervisor STATIC src/supervisor.cc src/field_network.cc)
target_link_libraries(mocap_supervisor PUBLIC mocap::ops PRIVATE mocap::io mocap::lcmtypes)
mocap_warnings(mocap_supervisor)

mocap_executable(mocap-launch SOURCES app/mocap_launch.cc DEPS mocap_supervisor mocap::io)
mocap_executable(mocap-record SOURCES app/mocap_record.cc DEPS mocap::io mocap::common mocap::lcmtypes mocap::link)
mocap_executable(mocap-demo SOURCES app/mocap_demo.cc app/field_demo.cc
  DEPS mocap_supervisor mocap::simulation mocap::fusion mocap::lcmtypes mocap::io mocap::link)

# systemd template units (cmake --install puts them in <prefix>/lib/systemd/system; set
# MOCAP_SYSTEMD_UNIT_DIR to change that). ExecStart names the executables where this install puts
# them: the units are written at install time from the prefix of the install (cmake --install
# --prefix P, or the configured one), so any prefix works; DESTDIR stages them unchanged.
set(MOCAP_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING "where the systemd units are installed (relative: under the prefix)")
foreach(unit mocap-sensord@ mocap-positiond@ mocap-fusiond@ mocap-launch@)
  set(_in ${CMAKE_CURRENT_SOURCE_DIR}/systemd/${unit}.service.in)
  set(_out ${CMAKE_CURRENT_BINARY_DIR}/systemd-install/${unit}.service)
  install(CODE "
    if(IS_ABSOLUTE \"${CMAKE_INSTALL_BINDIR}\")
      set(MOCAP_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
    else()
      set(MOCAP_BINDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}\")
    endif()
    configure_file(\"${_in}\" \"${_out}\" @ONLY)")
  install(FILES ${_out} DESTINATION ${MOCAP_SYSTEMD_UNIT_DIR})
endforeach()
install(DIRECTORY examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mocap/examples)

# Offline replay: the fusion node and the sensor daemon's calibrator, driven by a log's clock.
add_library(mocap_replay STATIC src/replay.cc src/sim_session.cc)
target_link_libraries(mocap_replay PUBLIC mocap::ops mocap_fusiond_lib mocap_sensord_lib mocap::io mocap::lcmtypes)
mocap_warnings(mocap_replay)
mocap_executable(mocap-replay SOURCES app/mocap_replay.cc DEPS mocap_replay mocap_supervisor mocap::io)

# Recordings of other systems (x-IMU3 GUI sessions, Xsens trials) into mocap's logs.
add_library(mocap_import STATIC src/recording_import.cc)
target_link_libraries(mocap_import PUBLIC mocap::ops mocap_sensord_lib mocap::io mocap::lcmtypes)
mocap_warnings(mocap_import)
mocap_executable(mocap-import SOURCES app/mocap_import.cc DEPS mocap_import mocap::io)

# Scoring a fused walk: reference agreement and gait joint angles.
add_library(mocap_gait_eval STATIC src/gait_eval.cc src/fused_log.cc)
target_link_libraries(mocap_gait_eval PUBLIC mocap::ops mocap::fusion mocap::interchange mocap_fusiond_lib mocap::io mocap::lcmtypes)
mocap_warnings(mocap_gait_eval)
mocap_executable(mocap-gait-eval SOURCES app/mocap_gait_eval.cc DEPS mocap_gait_eval mocap::render mocap::io)
