// mocap-record: records everything on an LCM udpm:// group into an LCM log (lcm-logger's format),
// reading the group with recvmmsg: lossless where lcm-logger, through LCM's receive path, drops
// (measured: 100 wearers x 15 sensors at 100 Hz, lcm-logger kept 41 % of the samples).
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <poll.h>
#include <string>

#include "mocap/common/flags.h"
#include "mocap/io/clock.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/udpm_receiver.h"

using namespace mocap;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  std::string url, prefix;
  double duration = 0;
  bool quiet = false, help = false;
  FlagParser flags("mocap-record",
                   "Records every message on an LCM udpm:// group into FILE, an LCM log as lcm-logger writes\n"
                   "it (each event stamped with its receive time), until SIGINT/SIGTERM or --duration.\n"
                   "It reads the group with recvmmsg (many datagrams per system call), so it keeps up where\n"
                   "lcm-logger drops. It counts what it could not have: datagrams that are not LCM's, and\n"
                   "fragments of messages never completed, datagrams the kernel dropped (a full receive\n"
                   "buffer). Channel names it writes are LCM's (1-63 printable characters), so the log reads\n"
                   "back with mocap's reader and LCM's. A status line every second (events/s, MB).\n"
                   "Exit: 0 recorded, 1 I/O error or no group, 2 bad flags.");
  flags.SetUsage("mocap-record [options] FILE");
  flags.AddString("lcm-url", 'l', &url, "URL", "udpm:// URL (default $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)");
  flags.AddString("prefix", 0, &prefix, "TEXT", "record only the channels that start with TEXT (default all)");
  flags.AddDouble("duration", 0, &duration, "stop after this many seconds (default 0: until SIGINT/SIGTERM)");
  flags.AddBool("quiet", 'q', &quiet, "no status line");
  flags.AddBool("help", 'h', &help, "show this help");
  std::string file;
  io::UdpmAddress addr;
  try {
    const auto pos = flags.Parse(argc, argv);
    if (help) {
      std::cout << flags.Help();
      return 0;
    }
    if (pos.size() != 1) throw FlagError("give the FILE to write");
    file = pos[0];
    if (url.empty()) {
      const char* env = std::getenv("LCM_DEFAULT_URL");
      url = env ? env : "udpm://239.255.76.67:7667?ttl=0";
    }
    if (!io::ParseUdpmUrl(url, &addr)) throw FlagError("--lcm-url: only udpm:// can be recorded, got '" + url + "'");
    if (!(duration >= 0)) throw FlagError("--duration: must be >= 0");
  } catch (const std::exception& e) {
    std::cerr << "mocap-record: " << e.what() << "\n";
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  try {
    // A large receive buffer unless the URL sets one: a disk stall must not drop datagrams.
    if (addr.recv_buf_size == 0) addr.recv_buf_size = 8 << 20;
    io::UdpmReceiver rx(addr);
    io::LcmLogWriter log(file);
    int64_t bytes = 0, events = 0, last_events = 0;
    const io::UdpmReceiver::Handler write = [&](const std::string& ch, const uint8_t* data, int size) {
      if (!prefix.empty() && ch.compare(0, prefix.size(), prefix) != 0) return;
      log.Write(ch, io::NowUtime(), data, static_cast<size_t>(size));
      bytes += size;
      ++events;
    };
    const int64_t t0 = io::MonotonicUs();
    int64_t next_status = t0 + 1000000;
    if (!quiet) std::fprintf(stderr, "mocap-record: recording %s into %s\n", url.c_str(), file.c_str());
    while (!g_stop) {
      const int64_t now = io::MonotonicUs();
      if (duration > 0 && now - t0 >= static_cast<int64_t>(duration * 1e6)) break;
      pollfd p{rx.fd(), POLLIN, 0};
      if (poll(&p, 1, 100) > 0) rx.Drain(write, 1000);
      if (!quiet && now >= next_status) {
        const auto& c = rx.counters();
        std::fprintf(stderr, "\rmocap-record: %lld events, %lld/s, %.1f MB, %lld not LCM's, %lld dropped by the kernel",
                     static_cast<long long>(events), static_cast<long long>(events - last_events),
                     1e-6 * static_cast<double>(bytes), static_cast<long long>(c.malformed),
                     static_cast<long long>(c.kernel_drops));
        last_events = events;
        next_status += 1000000;
      }
    }
    rx.Drain(write, 100000);  // what is waiting
    log.Close();
    const auto& c = rx.counters();
    std::fprintf(stderr,
                 "%smocap-record: %lld events (%.1f MB) in %s; %lld datagrams not LCM's, %lld fragments of %lld "
                 "incomplete messages, %lld datagrams dropped by the kernel (receive buffer full)\n",
                 quiet ? "" : "\n", static_cast<long long>(events), 1e-6 * static_cast<double>(bytes), file.c_str(),
                 static_cast<long long>(c.malformed), static_cast<long long>(c.fragments_dropped),
                 static_cast<long long>(c.messages_incomplete), static_cast<long long>(c.kernel_drops));
  } catch (const std::exception& e) {
    std::cerr << "mocap-record: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
