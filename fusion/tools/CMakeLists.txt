mocap_library(filter_cli SOURCES filter_cli.cc DEPS mocap::fusion mocap::common)
mocap_executable(mocap-filter SOURCES mocap_filter.cc DEPS mocap::filter_cli mocap::io)
mocap_executable(mocap-filter-eval SOURCES mocap_filter_eval.cc DEPS mocap::filter_cli mocap::io mocap::render Threads::Threads)
