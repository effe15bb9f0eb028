find_package(benchmark REQUIRED)
mocap_executable(mocap-bench-filter SOURCES filter_bench.cc DEPS mocap::fusion mocap::io benchmark::benchmark)
mocap_executable(mocap-bench-calibration SOURCES calibration_bench.cc DEPS mocap::sensor)
mocap_executable(mocap-bench-sensord SOURCES sensord_bench.cc DEPS mocap::lcmtypes mocap::io)
