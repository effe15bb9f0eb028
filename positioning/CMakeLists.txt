# mocap::positioning: NMEA parsing and the site frame (GeographicLib). Pure: no I/O, no clock, no LCM.
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
mocap_library(positioning SOURCES src/nmea.cc src/site_frame.cc src/root_filter.cc DEPS mocap::common)
target_include_directories(mocap_positioning SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
target_link_libraries(mocap_positioning PUBLIC ${GeographicLib_LIBRARIES})
