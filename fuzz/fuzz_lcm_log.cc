// The defensive LCM log reader (io::LcmLogReader) on arbitrary file contents (a memfd), read to
// the end and past every damage with Resync, as mocap-replay --resync does.
#include <sys/mman.h>
#include <unistd.h>

#include <stdexcept>
#include <string>

#include "fuzz_support.h"
#include "mocap/common/channels.h"
#include "mocap/io/lcm_log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const int fd = memfd_create("log", 0);
  if (fd < 0) return 0;
  if (size && write(fd, data, size) != static_cast<ssize_t>(size)) {
    close(fd);
    return 0;
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  try {
    mocap::io::LcmLogReader log(path);
    mocap::io::LogEvent ev;
    for (int guard = 0; guard < 100000; ++guard) {
      if (log.Next(&ev)) {
        if (!mocap::channels::IsValidLcmChannel(ev.channel)) mocap::fuzz::Finding("event with an invalid channel");
        if (ev.offset < 0 || ev.offset >= static_cast<int64_t>(size)) mocap::fuzz::Finding("event offset outside the file");
        continue;
      }
      if (!log.damaged() || !log.Resync()) break;
    }
  } catch (const std::runtime_error&) {
  }
  close(fd);
  return 0;
}
