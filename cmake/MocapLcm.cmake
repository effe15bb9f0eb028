# LCM: Debian's 1.3.1 ships no CMake package, so find the header, library and lcm-gen directly.
# Works with LCM 1.5's lcmConfig.cmake too where present (it provides lcm::lcm-static/lcm::lcm).
find_package(lcm QUIET CONFIG)
if(lcm_FOUND AND TARGET lcm::lcm)
  set(MOCAP_LCM_LIB lcm::lcm)
  if(TARGET lcm::lcm-gen)
    set(MOCAP_LCM_GEN $<TARGET_FILE:lcm::lcm-gen>)
  endif()
endif()
if(NOT MOCAP_LCM_LIB)
  find_path(MOCAP_LCM_INCLUDE_DIR lcm/lcm-cpp.hpp REQUIRED)
  find_library(MOCAP_LCM_LIBRARY lcm REQUIRED)
  add_library(mocap_lcm_imported INTERFACE)
  target_include_directories(mocap_lcm_imported SYSTEM INTERFACE ${MOCAP_LCM_INCLUDE_DIR})
  target_link_libraries(mocap_lcm_imported INTERFACE ${MOCAP_LCM_LIBRARY})
  install(TARGETS mocap_lcm_imported EXPORT mocapTargets)
  set(MOCAP_LCM_LIB mocap_lcm_imported)
endif()
if(NOT MOCAP_LCM_GEN)
  find_program(MOCAP_LCM_GEN lcm-gen REQUIRED)
endif()

# mocap_lcm_cpp(TARGET name PACKAGE pkg FILES a.lcm ...): generate C++ headers at build time.
# Header name = struct name, so each .lcm file holds exactly one struct named like the file.
function(mocap_lcm_cpp)
  cmake_parse_arguments(ARG "" "TARGET;PACKAGE" "FILES" ${ARGN})
  set(outdir ${CMAKE_CURRENT_BINARY_DIR}/include)
  set(headers)
  foreach(f ${ARG_FILES})
    get_filename_component(abs ${f} ABSOLUTE)
    get_filename_component(stem ${f} NAME_WE)
    set(h ${outdir}/${ARG_PACKAGE}/${stem}.hpp)
    add_custom_command(OUTPUT ${h}
      COMMAND ${MOCAP_LCM_GEN} --cpp --cpp-std c++11 --cpp-hpath ${outdir} ${abs}
      COMMAND ${CMAKE_COMMAND} -DFILE=${h} -P ${PROJECT_SOURCE_DIR}/cmake/LcmHarden.cmake
      DEPENDS ${abs} ${PROJECT_SOURCE_DIR}/cmake/LcmHarden.cmake
      COMMENT "lcm-gen ${stem}"
      VERBATIM)
    list(APPEND headers ${h})
  endforeach()
  add_custom_target(${ARG_TARGET}_gen DEPENDS ${headers})
  add_library(${ARG_TARGET} INTERFACE)
  add_dependencies(${ARG_TARGET} ${ARG_TARGET}_gen)
  # SYSTEM: generated decode() trips GCC 12 -Wmaybe-uninitialized.
  target_include_directories(${ARG_TARGET} SYSTEM INTERFACE
    $<BUILD_INTERFACE:${outdir}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${ARG_TARGET} INTERFACE ${MOCAP_LCM_LIB})
  install(DIRECTORY ${outdir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
