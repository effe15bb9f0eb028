find_package(benchmark REQUIRED)
mocap_executable(mocap-bench-filter SOURCES filter_bench.cc DEPS mocap::fusion mocap::io benchmark::benchmark)
