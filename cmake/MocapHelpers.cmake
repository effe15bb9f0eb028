# Helpers shared by every part of the tree.

# Warnings for our own code (generated LCM headers are included as SYSTEM).
function(mocap_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -pedantic)
  if(MOCAP_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# mocap_library(NAME SOURCES ... [DEPS ...]) -> target mocap_NAME, alias mocap::NAME,
# public headers in <dir>/include.
function(mocap_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(mocap_${name} ${ARG_SOURCES})
  add_library(mocap::${name} ALIAS mocap_${name})
  set_target_properties(mocap_${name} PROPERTIES EXPORT_NAME ${name}
                        POSITION_INDEPENDENT_CODE ON)
  target_include_directories(mocap_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(mocap_${name} PUBLIC cxx_std_17)
  target_link_libraries(mocap_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  mocap_warnings(mocap_${name})
  # sqrt() without the errno branch; results are unchanged (IEEE), errno is never read.
  target_compile_options(mocap_${name} PRIVATE -fno-math-errno)
  install(TARGETS mocap_${name} EXPORT mocapTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# mocap_executable(NAME SOURCES ... [DEPS ...]) -> installed executable in build/bin.
function(mocap_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_definitions(${name} PRIVATE MOCAP_VERSION="${PROJECT_VERSION}")
  mocap_warnings(${name})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# OpenCV: Debian's module packages ship no OpenCVConfig.cmake; find the pieces.
macro(mocap_find_opencv)
  find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs videoio)
  if(OpenCV_FOUND)
    add_library(mocap_opencv INTERFACE)
    target_link_libraries(mocap_opencv INTERFACE ${OpenCV_LIBS})
    target_include_directories(mocap_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
  else()
    find_path(MOCAP_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
    set(_cv_libs)
    foreach(_m core imgproc imgcodecs videoio)
      find_library(MOCAP_OPENCV_${_m}_LIB opencv_${_m} REQUIRED)
      list(APPEND _cv_libs ${MOCAP_OPENCV_${_m}_LIB})
    endforeach()
    add_library(mocap_opencv INTERFACE)
    target_link_libraries(mocap_opencv INTERFACE ${_cv_libs})
    target_include_directories(mocap_opencv SYSTEM INTERFACE ${MOCAP_OPENCV_INCLUDE_DIR})
  endif()
  install(TARGETS mocap_opencv EXPORT mocapTargets)
  # highgui (a live window) is optional: built when its header and library are found.
  find_path(MOCAP_OPENCV_HIGHGUI_INCLUDE_DIR opencv2/highgui.hpp PATH_SUFFIXES opencv4)
  find_library(MOCAP_OPENCV_HIGHGUI_LIB opencv_highgui)
  if(MOCAP_OPENCV_HIGHGUI_INCLUDE_DIR AND MOCAP_OPENCV_HIGHGUI_LIB)
    set(MOCAP_HAVE_HIGHGUI ON)
    message(STATUS "mocap: OpenCV highgui found: mocap-render --window is built")
  else()
    set(MOCAP_HAVE_HIGHGUI OFF)
    message(STATUS "mocap: no OpenCV highgui (libopencv-highgui-dev): mocap-render without --window")
  endif()
endmacro()
