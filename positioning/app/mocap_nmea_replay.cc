// mocap-nmea-replay: serves an NMEA recording over TCP (one client at a time, on 127.0.0.1 only), paced
// by the recording's GGA/RMC times, to feed gpsd (`gpsd -N -n -S PORT tcp://127.0.0.1:FEEDPORT`) or
// anything that reads a TCP NMEA stream. Comment lines ('#') are skipped; other lines, broken ones
// included, are sent as they are, each ending in CR LF.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "mocap/common/flags.h"
#include "mocap/common/number.h"
#include "mocap/io/line_reader.h"

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// UTC seconds of the day of a GGA or RMC line, or -1.
double EpochTime(const std::string& l) {
  if (l.size() < 14 || l[0] != '$') return -1;
  const std::string type = l.substr(3, 3);
  if (type != "GGA" && type != "RMC") return -1;
  const size_t c = l.find(',');
  if (c == std::string::npos || l.size() < c + 7) return -1;
  const std::string t = l.substr(c + 1, l.find(',', c + 1) - c - 1);
  if (t.size() < 6) return -1;
  double hhmmss = 0;
  if (!mocap::ParseNumber(t, &hhmmss) || !(hhmmss >= 0 && hhmmss < 240000)) return -1;
  const int hh = static_cast<int>(hhmmss / 10000), mm = static_cast<int>(hhmmss / 100) % 100;
  return hh * 3600 + mm * 60 + std::fmod(hhmmss, 100.0);
}

}  // namespace

int main(int argc, char** argv) {
  mocap::FlagParser flags("mocap-nmea-replay",
                          "Serves an NMEA file over TCP on 127.0.0.1, paced by its GGA/RMC times (see --speed).");
  flags.SetUsage("mocap-nmea-replay [options] FILE");
  flags.AddExit(mocap::exit_code::kOk, "served every client (--loops) or stopped by SIGINT/SIGTERM/--max-seconds");
  flags.AddExit(mocap::exit_code::kFailure, "the file or the socket failed");
  flags.AddExit(mocap::exit_code::kUsage, "bad flags");
  int port = 0, loops = 1;
  double speed = 1, max_seconds = 0, epoch_gap = 1;
  std::string port_file;
    flags.AddInt("port", 'p', &port, "TCP port to listen on, 0 = any free port (printed) (default 0)");
  flags.AddString("port-file", 0, &port_file, "FILE", "also write the port to this file once listening");
  flags.AddDouble("speed", 's', &speed, "pace multiplier, 0 = as fast as possible (default 1)");
  flags.AddDouble("max-gap", 0, &epoch_gap, "longest pause between epochs, s, for recordings with holes (default 1)");
  flags.AddInt("loops", 0, &loops, "play the file this many times per client, 0 = forever (default 1)");
  flags.AddDouble("max-seconds", 0, &max_seconds, "stop after this long, 0 = never (default 0)");
  std::vector<std::string> args;
  try {
    args = flags.ParseOrExit(argc, argv);
    if (args.size() != 1) throw mocap::FlagError("want exactly one FILE");
    if (port < 0 || port > 65535) throw mocap::FlagError("--port: must be in 0..65535");
    if (!(speed >= 0)) throw mocap::FlagError("--speed: must be >= 0");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mocap-nmea-replay: %s\n", e.what());
    return 2;
  }
  std::vector<std::string> lines;
  try {
    mocap::io::LineReader r(args[0]);
    std::string l;
    while (r.Next(&l))
      if (!l.empty() && l[0] != '#') lines.push_back(l);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mocap-nmea-replay: %s\n", e.what());
    return 1;
  }
  signal(SIGINT, OnSignal);
  signal(SIGTERM, OnSignal);
  signal(SIGPIPE, SIG_IGN);
  const int s = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  int one = 1;
  setsockopt(s, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(s, 1) != 0) {
    std::fprintf(stderr, "mocap-nmea-replay: listen on 127.0.0.1:%d: %s\n", port, std::strerror(errno));
    return 1;
  }
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  port = ntohs(a.sin_port);
  std::printf("%d\n", port);
  std::fflush(stdout);
  if (!port_file.empty()) {
    const std::string tmp = port_file + ".tmp";
    if (FILE* f = std::fopen(tmp.c_str(), "w")) {
      std::fprintf(f, "%d\n", port);
      std::fclose(f);
      std::rename(tmp.c_str(), port_file.c_str());
    }
  }
  std::fprintf(stderr, "mocap-nmea-replay: %zu lines from %s on 127.0.0.1:%d\n", lines.size(), args[0].c_str(), port);
  const auto t_start = std::chrono::steady_clock::now();
  auto expired = [&] {
    return g_stop || (max_seconds > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count() >= max_seconds);
  };
  while (!expired()) {
    timeval tv{0, 200000};
    setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const int c = accept4(s, nullptr, nullptr, SOCK_CLOEXEC);
    if (c < 0) continue;
    std::fprintf(stderr, "mocap-nmea-replay: client connected\n");
    long sent = 0;
    bool ok = true;
    for (int loop = 0; ok && (loops == 0 || loop < loops) && !expired(); ++loop) {
      double last_epoch = -1;
      for (const auto& l : lines) {
        if (expired()) break;
        const double e = EpochTime(l);
        if (e >= 0) {
          if (last_epoch >= 0 && e > last_epoch && speed > 0) {
            const double gap = std::min(e - last_epoch, epoch_gap) / speed;
            std::this_thread::sleep_for(std::chrono::duration<double>(gap));
          }
          if (e != last_epoch) last_epoch = e;
        }
        const std::string out = l + "\r\n";
        if (send(c, out.data(), out.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(out.size())) {
          ok = false;
          break;
        }
        ++sent;
      }
      std::fprintf(stderr, "mocap-nmea-replay: pass %d done, %ld lines sent\n", loop + 1, sent);
    }
    close(c);
    std::fprintf(stderr, "mocap-nmea-replay: client %s after %ld lines\n", ok ? "served" : "gone", sent);
  }
  close(s);
  return 0;
}
