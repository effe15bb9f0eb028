// mocap-record: records everything on an LCM udpm:// group into an LCM log (lcm-logger's format),
// reading the group with recvmmsg: lossless where lcm-logger, through LCM's receive path, drops
// (measured: 100 wearers x 15 sensors at 100 Hz, lcm-logger kept 41 % of the samples).
#include <signal.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <poll.h>
#include <string>

#include "mocap/common/channels.h"
#include "mocap/common/csv.h"
#include "mocap/common/flags.h"
#include "mocap/io/clock.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/progress.h"
#include "mocap/io/throttled_log.h"
#include "mocap/io/udpm_receiver.h"
#include "mocap/io/line_reader.h"
#include "mocap/link/auth.h"
#include "mocap/node_status_t.hpp"

#include <lcm/lcm-cpp.hpp>

using namespace mocap;

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  std::string url, prefix;
  double duration = 0, flush_interval = 0.5, max_buffer_mb = 64;
  bool quiet = false, append = false;
  FlagParser flags("mocap-record",
                   "Records every message on an LCM udpm:// group into FILE, an LCM log as lcm-logger writes\n"
                   "it (each event stamped with its receive time), until SIGINT/SIGTERM or --duration.\n"
                   "It reads the group with recvmmsg (many datagrams per system call), so it keeps up where\n"
                   "lcm-logger drops. It counts what it could not have: datagrams that are not LCM's, and\n"
                   "fragments of messages never completed, datagrams the kernel dropped (a full receive\n"
                   "buffer). Channel names it writes are LCM's (1-63 printable characters), so the log reads\n"
                   "back with mocap's reader and LCM's.\n"
                   "A recording is never truncated: when FILE exists and is not empty, the recording goes to\n"
                   "the next free numbered name (site.lcmlog -> site.1.lcmlog), or with --append after its\n"
                   "last whole event (a torn event at its end, from a recorder that was killed, is cut off;\n"
                   "mocap-launch restarts its recorder this way). Events are written every --flush-interval\n"
                   "(a SIGKILL loses at most that much); a write the disk refuses is reported at once (stderr,\n"
                   "and MOCAP/NODE/record: node_status_t with state ERROR and the reason), retried every\n"
                   "interval, held up to --max-buffer MB and then counted as dropped; the file always reads\n"
                   "back cleanly. A status line every second (events/s, MB), and MOCAP/NODE/record at 1 Hz.");
  flags.AddExit(exit_code::kOk, "recorded, everything received was written");
  flags.AddExit(exit_code::kFailure, "an I/O error (a write failed: the reason is printed at once), or no group");
  flags.AddExit(exit_code::kUsage, "bad flags");
  flags.SetUsage("mocap-record [options] FILE");
  flags.AddString("lcm-url", 'l', &url, "URL", "udpm:// URL (default $LCM_DEFAULT_URL or udpm://239.255.76.67:7667?ttl=0)");
  flags.AddString("prefix", 0, &prefix, "TEXT", "record only the channels that start with TEXT (default all)");
  flags.AddDouble("duration", 0, &duration, "stop after this many seconds (default 0: until SIGINT/SIGTERM)");
  flags.AddBool("append", 'a', &append, "append to FILE after its last whole event (default: never touch an existing FILE)");
  flags.AddDouble("flush-interval", 0, &flush_interval, "write to the file at least this often, s, 0.01..10");
  flags.AddDouble("max-buffer", 0, &max_buffer_mb, "MB held while the disk refuses writes, 1..4096; beyond: dropped, counted");
  flags.AddBool("quiet", 'q', &quiet, "no status line");
  std::string key_file, node_name = "record";
  flags.AddString("node-name", 0, &node_name, "NAME",
                  "its name in its node status, MOCAP/NODE/<NAME> ([A-Za-z0-9_-]{1,32}; a body computer's: record-<wearer>,\n"
                  "so that the base's group can tell them apart) (default record)");
  flags.AddString("key", 'k', &key_file, "FILE",
                  "the site key ([siphash|blake2b] 64 hex digits, a file of mode 0600): sign MOCAP/NODE/record (a field site's bridges\n"
                  "forward only signed messages); what it records it records as received");
  std::string file;
  io::UdpmAddress addr;
  link::MessageAuth auth;
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (pos.size() != 1) throw FlagError("give the FILE to write");
    file = pos[0];
    if (url.empty()) {
      const char* env = std::getenv("LCM_DEFAULT_URL");
      url = env ? env : "udpm://239.255.76.67:7667?ttl=0";
    }
    if (!io::ParseUdpmUrl(url, &addr)) throw FlagError("--lcm-url: only udpm:// can be recorded, got '" + url + "'");
    if (!(duration >= 0)) throw FlagError("--duration: must be >= 0");
    if (!(flush_interval >= 0.01 && flush_interval <= 10)) throw FlagError("--flush-interval: 0.01..10 s");
    if (!(max_buffer_mb >= 1 && max_buffer_mb <= 4096)) throw FlagError("--max-buffer: 1..4096 MB");
    if (!channels::IsValidWearerName(node_name)) throw FlagError("--node-name: '" + node_name + "' is not [A-Za-z0-9_-]{1,32}");
    if (!key_file.empty()) {
      try {
        // A sender id of its own on the site: each body computer records (one host name in a demo's
        // namespaces, so the file's path too).
        char host[256] = {};
        gethostname(host, sizeof host - 1);
        auth = link::MessageAuth(link::ParseSiteKey(io::ReadSecretFile(key_file)), std::string("record/") + host + "/" + file,
                                 static_cast<uint64_t>(io::NowUtime()));
      } catch (const std::exception& e) {
        throw FlagError(std::string("--key: ") + e.what());
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "mocap-record: " << e.what() << "\n";
    return exit_code::kUsage;
  }
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  io::ThrottledLog tlog("mocap-record");
  int rc = exit_code::kOk;
  try {
    // A large receive buffer unless the URL sets one: a disk stall must not drop datagrams.
    if (addr.recv_buf_size == 0) addr.recv_buf_size = 8 << 20;
    io::UdpmReceiver rx(addr);
    io::LcmLogWriter log(file, append ? io::LogOpen::kAppend : io::LogOpen::kNew,
                         static_cast<size_t>(max_buffer_mb * (1 << 20)));
    if (log.path() != file) tlog.Info(file + " exists: recording into " + log.path());
    if (log.appended_after() > 0 || log.torn_bytes_cut() > 0)
      tlog.Info("appending to " + log.path() + " after its " + std::to_string(log.appended_after()) + " events" +
                (log.torn_bytes_cut() ? " (cut a torn event of " + std::to_string(log.torn_bytes_cut()) + " bytes at its end)" : ""));
    lcm::LCM status_lcm(url);  // our own status, on the group we record (so it is recorded too)
    int64_t events = 0, last_events = 0, bytes = 0;
    const io::UdpmReceiver::Handler write = [&](const std::string& ch, const uint8_t* data, int size) {
      if (!prefix.empty() && ch.compare(0, prefix.size(), prefix) != 0) return;
      log.Write(ch, io::NowUtime(), data, static_cast<size_t>(size));
      bytes += size;
      ++events;
    };
    std::string reported_error;
    auto flush = [&] {
      if (log.Flush()) {
        if (!reported_error.empty()) tlog.Info("writing to " + log.path() + " again");
        reported_error.clear();
        return;
      }
      rc = exit_code::kFailure;
      if (log.error() != reported_error) {
        reported_error = log.error();
        tlog.Info("cannot write " + log.path() + ": " + log.error() + " (holding " +
                  std::to_string(log.buffered_bytes() >> 10) + " KiB, retrying every " + csv::FormatDouble(flush_interval) + " s)");
      } else {
        tlog.Warn("write", "cannot write " + log.path() + ": " + log.error() + "; holding " +
                               std::to_string(log.buffered_bytes() >> 10) + " KiB, " +
                               std::to_string(log.events_dropped()) + " events dropped so far");
      }
    };
    auto publish_status = [&] {
      if (!status_lcm.good()) return;
      const auto& c = rx.counters();
      node_status_t n;
      n.utime = io::NowUtime();
      n.node = node_name;
      n.pid = static_cast<int32_t>(getpid());
      n.state = reported_error.empty() ? 1 : 3;  // sensor_health_t.STATE_OK / STATE_ERROR
      const std::vector<std::pair<std::string, int64_t>> nc = {
          {"events", events},
          {"events_written", log.events_written()},
          {"bytes_written", log.bytes_written()},
          {"events_dropped", log.events_dropped()},
          {"write_errors", log.write_errors()},
          {"bytes_buffered", static_cast<int64_t>(log.buffered_bytes())},
          {"datagrams_malformed", c.malformed},
          {"fragments_dropped", c.fragments_dropped},
          {"messages_incomplete", c.messages_incomplete},
          {"kernel_drops", c.kernel_drops}};
      for (const auto& [k, v] : nc) {
        n.counter_names.push_back(k);
        n.counter_values.push_back(v);
      }
      n.num_counters = static_cast<int32_t>(nc.size());
      n.last_error = reported_error.empty() ? "" : "cannot write " + log.path() + ": " + reported_error;
      const std::string ch = channels::NodeStatus(node_name), bytes = auth.Encode(ch, n);
      status_lcm.publish(ch, bytes.data(), static_cast<unsigned>(bytes.size()));
    };
    const int64_t t0 = io::MonotonicUs();
    const int64_t flush_us = static_cast<int64_t>(flush_interval * 1e6);
    int64_t next_status = t0 + 1000000, next_flush = t0 + flush_us;
    io::Progress bar("mocap-record", !quiet);
    tlog.Info("recording " + url + " into " + log.path());
    while (!g_stop) {
      const int64_t now = io::MonotonicUs();
      if (duration > 0 && now - t0 >= static_cast<int64_t>(duration * 1e6)) break;
      pollfd p{rx.fd(), POLLIN, 0};
      const int wait_ms = static_cast<int>(std::clamp<int64_t>((std::min(next_flush, next_status) - now) / 1000, 0, 100));
      if (poll(&p, 1, wait_ms) > 0) rx.Drain(write, 1000);
      if (io::MonotonicUs() >= next_flush) {
        flush();
        next_flush = io::MonotonicUs() + flush_us;
      }
      if (now >= next_status) {
        publish_status();
        const auto& c = rx.counters();
        char line[256];
        std::snprintf(line, sizeof line, "%lld events, %lld/s, %.1f MB written, %lld not LCM's, %lld dropped by the kernel%s",
                      static_cast<long long>(events), static_cast<long long>(events - last_events),
                      1e-6 * static_cast<double>(log.bytes_written()), static_cast<long long>(c.malformed),
                      static_cast<long long>(c.kernel_drops), reported_error.empty() ? "" : ", WRITE FAILING");
        bar.Update(-1, line);
        last_events = events;
        next_status += 1000000;
      }
    }
    rx.Drain(write, 100000);  // what is waiting
    flush();
    publish_status();
    bar.Finish();
    const auto& c = rx.counters();
    const int64_t unwritten = events - log.events_written();  // held when the disk refused, or dropped
    std::fprintf(stderr,
                 "mocap-record: %lld events received, %lld written (%.1f MB) in %s; %lld not written; %lld datagrams "
                 "not LCM's, %lld fragments of %lld incomplete messages, %lld datagrams dropped by the kernel (receive "
                 "buffer full)\n",
                 static_cast<long long>(events), static_cast<long long>(log.events_written()),
                 1e-6 * static_cast<double>(log.bytes_written()), log.path().c_str(), static_cast<long long>(unwritten),
                 static_cast<long long>(c.malformed), static_cast<long long>(c.fragments_dropped),
                 static_cast<long long>(c.messages_incomplete), static_cast<long long>(c.kernel_drops));
    log.Close();
  } catch (const std::exception& e) {
    std::cerr << "mocap-record: " << e.what() << "\n";
    return exit_code::kFailure;
  }
  return rc;
}
