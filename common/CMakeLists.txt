# mocap::common: pure helpers (math, segments, channel names, CSV field parsing, the JSON writer). No I/O.
mocap_library(common SOURCES
  src/quat.cc
  src/segments.cc
  src/channels.cc
  src/csv.cc
  src/number.cc
  src/flags.cc
  src/key_value.cc
  src/json.cc)

# mocap::io: file helpers for the executables (gzip-transparent line reader). Libraries of the
# product do not link it.
mocap_library(io SOURCES src/io/line_reader.cc src/io/netns.cc src/io/daemon_support.cc src/io/data_dir.cc src/io/lcm_log.cc src/io/udpm_receiver.cc src/io/progress.cc DEPS mocap::common PRIVATE_DEPS ZLIB::ZLIB)
target_compile_definitions(mocap_io PRIVATE
  MOCAP_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/sensor_daemon/data"
  MOCAP_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/mocap")
target_compile_definitions(mocap_common PRIVATE MOCAP_VERSION="${PROJECT_VERSION}")
