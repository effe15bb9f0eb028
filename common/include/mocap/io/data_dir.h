#pragma once
// Where the bundled data (the BVH clips) is: $MOCAP_DATA_DIR, else the source tree's
// sensor_daemon/data, else the installed share/mocap.
#include <string>

namespace mocap::io {

std::string DataDir();

}  // namespace mocap::io
