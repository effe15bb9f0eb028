# mocap::render: drawing (to cv::Mat), no I/O. The avatar compositor joins it later.
mocap_library(render SOURCES src/plot.cc src/camera.cc src/scene.cc DEPS mocap_opencv mocap::common)

mocap_executable(mocap-render SOURCES app/mocap_render.cc DEPS mocap::render mocap::lcmtypes mocap::common mocap::io mocap::link)
if(MOCAP_HAVE_HIGHGUI)
  target_link_libraries(mocap-render PRIVATE ${MOCAP_OPENCV_HIGHGUI_LIB})
  target_compile_definitions(mocap-render PRIVATE MOCAP_HAVE_HIGHGUI=1)
endif()
