#include "mocap/io/netns.h"

#include <fstream>
#include <string>

namespace mocap::io {

bool OnlyLoopbackInterfaces() {
  std::ifstream f("/proc/net/dev");
  if (!f) return false;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    if (++n <= 2) continue;  // two header lines
    std::string name = line.substr(0, line.find(':'));
    name.erase(0, name.find_first_not_of(' '));
    if (name != "lo") return false;
  }
  return true;
}

}  // namespace mocap::io
