#include "mocap/io/data_dir.h"

#include <unistd.h>

#include <cstdlib>

namespace mocap::io {

std::string DataDir() {
  if (const char* e = std::getenv("MOCAP_DATA_DIR"); e && *e) return e;
  for (const char* d : {MOCAP_SOURCE_DATA_DIR, MOCAP_INSTALL_DATA_DIR}) {
    if (access((std::string(d) + "/bvh/09_01.bvh").c_str(), R_OK) == 0) return d;
  }
  return MOCAP_SOURCE_DATA_DIR;
}

}  // namespace mocap::io
