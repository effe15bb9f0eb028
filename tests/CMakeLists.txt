find_package(GTest REQUIRED)
include(GoogleTest)

function(mocap_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE MOCAP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  mocap_warnings(${name})
  if(MOCAP_SANITIZE)
    # Children the tests start inherit it: third-party leaks (Qt, D-Bus) are not ours.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
                         ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/sanitizer.supp")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)
  endif()
endfunction()

mocap_test(mocap_common_tests SOURCES
  common/quat_test.cc common/channels_test.cc common/csv_flags_test.cc common/json_test.cc common/stats_test.cc
  DEPS mocap::common)

mocap_test(mocap_lcmtypes_tests SOURCES lcmtypes/lcmtypes_test.cc DEPS mocap::lcmtypes)

mocap_test(mocap_link_tests SOURCES link/auth_test.cc DEPS mocap::link mocap::lcmtypes)

mocap_test(mocap_body_tests SOURCES body/body_model_test.cc body/joint_angles_test.cc DEPS mocap::body)

find_package(TinyGLTF REQUIRED)
mocap_test(mocap_interchange_tests SOURCES interchange/posture_export_test.cc interchange/scene_export_test.cc interchange/opensim_sto_test.cc interchange/vmc_test.cc
  DEPS mocap::interchange mocap::sensor TinyGLTF::TinyGLTF)

mocap_test(mocap_fusion_tests SOURCES
  fusion/attitude_estimator_test.cc
  fusion/gauss_newton_filter_test.cc
  fusion/broad_regression_test.cc
  fusion/async_stream_test.cc
  fusion/xio_ahrs_test.cc
  fusion/heading_start_test.cc
  DEPS mocap::fusion mocap::io mocap::sensor)
# Figures measured on the bundled trial with the default parameters (see the test's comment).
target_compile_definitions(mocap_fusion_tests PRIVATE
  TRIAL36_TOTAL_9D=1.60 TRIAL36_INCL_9D=0.55 TRIAL36_INCL_6D=0.55)

mocap_test(mocap_tools_tests SOURCES tools/mocap_filter_cli_test.cc DEPS mocap::common ZLIB::ZLIB)
target_compile_definitions(mocap_tools_tests PRIVATE MOCAP_FILTER_BIN="$<TARGET_FILE:mocap-filter>"
  MOCAP_FILTER_EVAL_BIN="$<TARGET_FILE:mocap-filter-eval>")
add_dependencies(mocap_tools_tests mocap-filter mocap-filter-eval)

mocap_test(mocap_sensor_tests SOURCES sensor/simulator_test.cc sensor/calibration_test.cc sensor/device_clock_test.cc sensor/xsens_export_test.cc sensor/xio_recording_test.cc sensor/ximu3_protocol_test.cc sensor/iio_test.cc
  sensor/simulated_wearer_test.cc
  DEPS mocap::sensor mocap::simulation mocap::io)
target_compile_definitions(mocap_sensor_tests PRIVATE MOCAP_SENSOR_DATA_DIR="${PROJECT_SOURCE_DIR}/sensor_daemon/data")

mocap_test(mocap_body_root_tests SOURCES fusion/body_root_test.cc DEPS mocap::fusion mocap::sensor mocap::simulation mocap::positioning mocap::io)
target_compile_definitions(mocap_body_root_tests PRIVATE MOCAP_SENSOR_DATA_DIR="${PROJECT_SOURCE_DIR}/sensor_daemon/data")
mocap_test(mocap_stress_tests SOURCES fusion/stress_suite_test.cc DEPS mocap::fusion mocap::sensor mocap::simulation)

mocap_test(mocap_sensord_tests SOURCES sensor/sensord_test.cc DEPS mocap::sensor mocap::lcmtypes mocap::io util)
target_compile_definitions(mocap_sensord_tests PRIVATE MOCAP_SENSORD_BIN="$<TARGET_FILE:mocap-sensord>")
add_dependencies(mocap_sensord_tests mocap-sensord)

# Real multicast, only inside a private network namespace with a loopback multicast route: ctest
# runs the test binary through unshare (root, which the README's setup has). Skipped tests are
# reported as such by GoogleTest inside that one ctest entry.
add_executable(mocap_sensord_multicast_tests sensor/sensord_multicast_test.cc)
target_link_libraries(mocap_sensord_multicast_tests PRIVATE mocap::lcmtypes mocap::io mocap::common mocap::positioning GTest::gtest GTest::gtest_main)
target_compile_definitions(mocap_sensord_multicast_tests PRIVATE MOCAP_SENSORD_BIN="$<TARGET_FILE:mocap-sensord>"
  MOCAP_FUSIOND_BIN="$<TARGET_FILE:mocap-fusiond>" MOCAP_CMD_BIN="$<TARGET_FILE:mocap-cmd>"
  MOCAP_POSITIOND_BIN="$<TARGET_FILE:mocap-positiond>")
mocap_warnings(mocap_sensord_multicast_tests)
add_dependencies(mocap_sensord_multicast_tests mocap-sensord mocap-fusiond mocap-cmd mocap-positiond)
add_test(NAME SensordMulticast.InPrivateNetworkNamespace
  COMMAND unshare -n sh -c "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec $<TARGET_FILE:mocap_sensord_multicast_tests>")
set_tests_properties(SensordMulticast.InPrivateNetworkNamespace PROPERTIES TIMEOUT 120)

mocap_test(mocap_calibrate_tests SOURCES sensor/calibrate_cli_test.cc DEPS mocap::sensor mocap::io)
target_compile_definitions(mocap_calibrate_tests PRIVATE MOCAP_CALIBRATE_BIN="$<TARGET_FILE:mocap-calibrate>")
add_dependencies(mocap_calibrate_tests mocap-calibrate)

mocap_test(mocap_fusiond_tests SOURCES fusion/fusion_node_test.cc fusion/fusion_node_hostile_test.cc DEPS mocap_fusiond_lib)
mocap_test(mocap_fusiond_wearer_tests SOURCES fusion/fusion_node_wearer_test.cc DEPS mocap_fusiond_lib mocap::simulation mocap::sensor mocap::io)
target_compile_definitions(mocap_fusiond_wearer_tests PRIVATE MOCAP_SENSOR_DATA_DIR="${PROJECT_SOURCE_DIR}/sensor_daemon/data")

mocap_test(mocap_export_tests SOURCES tools/mocap_export_cli_test.cc DEPS mocap::fusion mocap::sensor mocap::io mocap::lcmtypes)
target_compile_definitions(mocap_export_tests PRIVATE MOCAP_EXPORT_BIN="$<TARGET_FILE:mocap-export>")
add_dependencies(mocap_export_tests mocap-export)

mocap_test(mocap_positioning_tests SOURCES positioning/nmea_test.cc positioning/root_filter_test.cc positioning/uwb_sim_test.cc
  DEPS mocap::positioning mocap::io)

mocap_test(mocap_positiond_tests SOURCES positioning/positiond_test.cc DEPS mocap::positioning mocap::io mocap::lcmtypes)
target_compile_definitions(mocap_positiond_tests PRIVATE MOCAP_POSITIOND_BIN="$<TARGET_FILE:mocap-positiond>"
  MOCAP_NMEA_REPLAY_BIN="$<TARGET_FILE:mocap-nmea-replay>")
add_dependencies(mocap_positiond_tests mocap-positiond mocap-nmea-replay)

mocap_test(mocap_render_tests SOURCES render/render_test.cc DEPS mocap::render mocap::fusion)
mocap_test(mocap_render_cli_tests SOURCES render/render_cli_test.cc DEPS mocap::fusion mocap::lcmtypes mocap_opencv)
target_compile_definitions(mocap_render_cli_tests PRIVATE MOCAP_RENDER_BIN="$<TARGET_FILE:mocap-render>")
if(MOCAP_HAVE_HIGHGUI)
  target_compile_definitions(mocap_render_cli_tests PRIVATE MOCAP_HAVE_HIGHGUI=1)
endif()
add_dependencies(mocap_render_cli_tests mocap-render)

mocap_test(mocap_ops_tests SOURCES ops/ops_test.cc DEPS mocap_supervisor mocap::io mocap::lcmtypes)
target_compile_definitions(mocap_ops_tests PRIVATE MOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MOCAP_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}" MOCAP_BUILD_DIR="${PROJECT_BINARY_DIR}"
  MOCAP_INSTALL_PREFIX="${CMAKE_INSTALL_PREFIX}")
add_dependencies(mocap_ops_tests mocap-launch mocap-sensord mocap-positiond mocap-fusiond)

# The end-to-end demo as CI runs it: real processes over multicast in the private namespace that
# mocap-demo makes for itself (root); the test checks its summary.
add_executable(mocap_demo_e2e_tests ops/demo_e2e_test.cc)
target_link_libraries(mocap_demo_e2e_tests PRIVATE mocap_supervisor mocap::io GTest::gtest GTest::gtest_main)
target_compile_definitions(mocap_demo_e2e_tests PRIVATE MOCAP_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
mocap_warnings(mocap_demo_e2e_tests)
add_dependencies(mocap_demo_e2e_tests mocap-demo mocap-sensord mocap-positiond mocap-fusiond mocap-render mocap-launch
                 mocap-bridge mocap-record)
add_test(NAME MocapDemo.EndToEndInPrivateNamespace COMMAND mocap_demo_e2e_tests --gtest_filter=MocapDemo.ThreeWearers*)
add_test(NAME MocapDemo.FieldSiteInNamespaces COMMAND mocap_demo_e2e_tests --gtest_filter=MocapDemo.FieldSite*)
set_tests_properties(MocapDemo.EndToEndInPrivateNamespace PROPERTIES TIMEOUT 240 RESOURCE_LOCK demo)
set_tests_properties(MocapDemo.FieldSiteInNamespaces PROPERTIES TIMEOUT 320 RESOURCE_LOCK demo)

mocap_test(mocap_import_tests SOURCES ops/recording_import_test.cc ops/gait_eval_test.cc ops/real_recording_test.cc
  DEPS mocap_import mocap_gait_eval mocap::io)
target_compile_definitions(mocap_import_tests PRIVATE MOCAP_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
add_dependencies(mocap_import_tests mocap-import mocap-replay mocap-gait-eval mocap-render mocap-export)

mocap_test(mocap_replay_tests SOURCES ops/replay_test.cc DEPS mocap_replay mocap_supervisor)
target_compile_definitions(mocap_replay_tests PRIVATE MOCAP_REPLAY_BIN="$<TARGET_FILE:mocap-replay>")
add_dependencies(mocap_replay_tests mocap-replay mocap-render)

# lcm-logplayer into a live mocap-fusiond over multicast: in a private namespace, like the others.
add_executable(mocap_playback_multicast_tests ops/playback_multicast_test.cc ops/live_recording_multicast_test.cc)
target_link_libraries(mocap_playback_multicast_tests PRIVATE mocap_replay mocap_import mocap_gait_eval mocap_supervisor
  mocap::render GTest::gtest GTest::gtest_main)
target_include_directories(mocap_playback_multicast_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(mocap_playback_multicast_tests PRIVATE MOCAP_FUSIOND_BIN="$<TARGET_FILE:mocap-fusiond>"
  MOCAP_RECORD_BIN="$<TARGET_FILE:mocap-record>" MOCAP_RENDER_BIN="$<TARGET_FILE:mocap-render>"
  MOCAP_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}" MOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MOCAP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
mocap_warnings(mocap_playback_multicast_tests)
add_dependencies(mocap_playback_multicast_tests mocap-fusiond mocap-record mocap-render mocap-launch mocap-sensord)
add_test(NAME FusionMulticast.PlaybackAndReceiverInPrivateNamespace
  COMMAND unshare -n sh -c "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec $<TARGET_FILE:mocap_playback_multicast_tests>")
set_tests_properties(FusionMulticast.PlaybackAndReceiverInPrivateNamespace PROPERTIES TIMEOUT 120)

mocap_test(mocap_io_tests SOURCES io/udpm_reassembler_test.cc io/lcm_log_writer_test.cc io/line_reader_test.cc DEPS mocap::io)

# The fuzz harnesses as ordinary code: each entry point renamed so that one test runs them all.
set(_fuzz_libs mocap::lcmtypes mocap::io mocap::positioning mocap::sensor mocap::ops mocap_import mocap::common)
set(_fuzz_objs)
foreach(_h fuzz_lcm_decode fuzz_udpm fuzz_lcm_log fuzz_nmea fuzz_uwb fuzz_marg_line fuzz_csv fuzz_site_config
           fuzz_calibration fuzz_bvh fuzz_xsens fuzz_ximu3 fuzz_device_map)
  add_library(${_h}_harness OBJECT ${PROJECT_SOURCE_DIR}/fuzz/${_h}.cc)
  target_compile_definitions(${_h}_harness PRIVATE LLVMFuzzerTestOneInput=MocapFuzz_${_h})
  target_link_libraries(${_h}_harness PRIVATE ${_fuzz_libs})
  mocap_warnings(${_h}_harness)
  list(APPEND _fuzz_objs ${_h}_harness)
endforeach()
mocap_test(mocap_fuzz_regression_tests SOURCES fuzz/fuzz_regressions_test.cc DEPS ${_fuzz_objs} ${_fuzz_libs})
target_compile_definitions(mocap_fuzz_regression_tests PRIVATE MOCAP_FUZZ_DIR="${PROJECT_SOURCE_DIR}/fuzz")

# Every executable's command line (help, version, exit codes, one number parser), the benches'
# too when they are built.
set(_cli_bins)
set(_cli_targets)
foreach(_b mocap-sensord mocap-calibrate mocap-fusiond mocap-filter mocap-filter-eval mocap-cmd mocap-export
           mocap-positiond mocap-nmea-replay mocap-render mocap-launch mocap-demo mocap-record mocap-replay
           mocap-import mocap-gait-eval mocap-vmc mocap-bench-vmc mocap-bench-export mocap-bridge
           mocap-bench-filter mocap-bench-calibration mocap-bench-sensord mocap-posture-bench mocap-bench-root
           mocap-bench-render mocap-bench-ops mocap-bench-attack mocap-bench-link mocap-bench-bridge
           mocap-bench-stress)
  if(TARGET ${_b})
    list(APPEND _cli_bins "$<TARGET_FILE:${_b}>")
    list(APPEND _cli_targets ${_b})
  endif()
endforeach()
list(LENGTH _cli_targets _cli_count)
string(JOIN "\;" _cli_joined ${_cli_bins})
mocap_test(mocap_cli_tests SOURCES tools/cli_test.cc)
target_compile_definitions(mocap_cli_tests PRIVATE "MOCAP_CLI_BINS=\"${_cli_joined}\"" MOCAP_CLI_COUNT=${_cli_count}
  MOCAP_VERSION="${PROJECT_VERSION}" MOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(mocap_cli_tests ${_cli_targets})

# The installed tree: cmake --install into a temporary prefix and with DESTDIR, an external
# find_package(mocap) consumer of every exported library, the systemd units verified and rated.
# (Not in a sanitizer build: its static libraries need the sanitizer runtime in the consumer.)
if(NOT MOCAP_SANITIZE)
  add_test(NAME Install.PrefixDestdirConsumerAndUnits
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/check.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(Install.PrefixDestdirConsumerAndUnits PROPERTIES TIMEOUT 600)
endif()

# The exports read back by a reader that shares no code with mocap (plain Python: its own BVH parser
# and forward kinematics): joint positions within 1 mm of the CSV's postures, every option.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Export.BvhAndCsvReadBackByAnIndependentReader
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/export_readback.py
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_CURRENT_SOURCE_DIR}/data ${CMAKE_CURRENT_BINARY_DIR}/export_readback)
set_tests_properties(Export.BvhAndCsvReadBackByAnIndependentReader PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "1 passed, 0 failed")

# tools/tune_filter.py's cross-validation on a small subset (BROAD trial 36 cut in three trials):
# folds, held-out figures and the choice as the tool promises them.
add_test(NAME Tools.TuneFilterCrossValidates
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/tune_filter_cv.py
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_CURRENT_SOURCE_DIR}/data ${CMAKE_CURRENT_BINARY_DIR}/tune_filter_cv
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(Tools.TuneFilterCrossValidates PROPERTIES TIMEOUT 600 PASS_REGULAR_EXPRESSION "OK: 3 folds")

# tools/field_deviation.py on a synthetic trial whose field turns 10 deg half-way (and, with the
# benchmarks built, on the stress suite's uniform and gradient classes).
if(MOCAP_BUILD_BENCHMARKS)
  set(FIELD_DEVIATION_SUITE with-suite ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
endif()
add_test(NAME Tools.FieldDeviationMeasuresTheField
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tools/field_deviation_test.py
                 ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/field_deviation ${FIELD_DEVIATION_SUITE})
set_tests_properties(Tools.FieldDeviationMeasuresTheField PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "OK: synthetic field"
  FAIL_REGULAR_EXPRESSION "FAIL:")

# mocap-vmc over real multicast, in a private network namespace (as the sensord multicast test).
add_executable(mocap_vmc_live_tests interchange/vmc_live_test.cc)
target_link_libraries(mocap_vmc_live_tests PRIVATE mocap::interchange mocap::lcmtypes mocap::io PkgConfig::LIBLO
  GTest::gtest GTest::gtest_main)
target_include_directories(mocap_vmc_live_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(mocap_vmc_live_tests PRIVATE MOCAP_VMC_BIN="$<TARGET_FILE:mocap-vmc>")
mocap_warnings(mocap_vmc_live_tests)
add_dependencies(mocap_vmc_live_tests mocap-vmc)
add_test(NAME VmcLive.InPrivateNetworkNamespace
  COMMAND unshare -n sh -c "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec $<TARGET_FILE:mocap_vmc_live_tests>")
set_tests_properties(VmcLive.InPrivateNetworkNamespace PROPERTIES TIMEOUT 120)

# The Python package (build/python): its reader decodes a demo log as the C++ reader does.
add_test(NAME Python.ReaderDecodesADemoLogAsTheCppReader
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python/reader_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(Python.ReaderDecodesADemoLogAsTheCppReader PROPERTIES TIMEOUT 300)

# The site key on a live group: mocap-sensord, mocap-fusiond and mocap-cmd over real multicast in a
# private network namespace, strangers injected.
add_executable(mocap_auth_live_tests link/auth_multicast_test.cc)
target_link_libraries(mocap_auth_live_tests PRIVATE mocap::link mocap::lcmtypes mocap::io GTest::gtest GTest::gtest_main)
target_include_directories(mocap_auth_live_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(mocap_auth_live_tests PRIVATE MOCAP_SENSORD_BIN="$<TARGET_FILE:mocap-sensord>"
  MOCAP_FUSIOND_BIN="$<TARGET_FILE:mocap-fusiond>" MOCAP_CMD_BIN="$<TARGET_FILE:mocap-cmd>"
  MOCAP_EXPORT_BIN="$<TARGET_FILE:mocap-export>")
mocap_warnings(mocap_auth_live_tests)
add_dependencies(mocap_auth_live_tests mocap-sensord mocap-fusiond mocap-cmd mocap-export)
add_test(NAME AuthLive.InPrivateNetworkNamespace
  COMMAND unshare -n sh -c "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec $<TARGET_FILE:mocap_auth_live_tests>")
set_tests_properties(AuthLive.InPrivateNetworkNamespace PROPERTIES TIMEOUT 180)

# mocap-bridge with a real mosquitto broker in a private network namespace.
add_executable(mocap_bridge_tests link/bridge_test.cc)
target_link_libraries(mocap_bridge_tests PRIVATE mocap::link mocap::lcmtypes mocap::io GTest::gtest GTest::gtest_main)
target_include_directories(mocap_bridge_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(mocap_bridge_tests PRIVATE MOCAP_BRIDGE_BIN="$<TARGET_FILE:mocap-bridge>")
mocap_warnings(mocap_bridge_tests)
add_dependencies(mocap_bridge_tests mocap-bridge)
add_test(NAME Bridge.InPrivateNetworkNamespace
  COMMAND unshare -n sh -c "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec $<TARGET_FILE:mocap_bridge_tests>")
set_tests_properties(Bridge.InPrivateNetworkNamespace PROPERTIES TIMEOUT 240)
