// BVH motion files (sensor::ParseBvh, the simulator's motion source): errors are
// std::runtime_error naming the line; a clip that parses can be posed at its first frame.
#include <stdexcept>
#include <string>

#include "mocap/sensor/bvh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const mocap::sensor::BvhClip clip = mocap::sensor::ParseBvh(text);
    if (!clip.frames.empty()) mocap::sensor::ForwardKinematics(clip, 0);
  } catch (const std::runtime_error&) {
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
