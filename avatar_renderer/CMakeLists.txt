# mocap::render: drawing (to cv::Mat), no I/O. The avatar compositor joins it later.
mocap_library(render SOURCES src/plot.cc src/camera.cc src/scene.cc DEPS mocap_opencv mocap::common)
