// mocap-cmd: sends one command to the running processes and prints their answers.
#include <unistd.h>
#include <poll.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <lcm/lcm-cpp.hpp>
#include <random>
#include <set>
#include <utility>

#include "mocap/common/lcm_decode.h"
#include "mocap/io/udpm_receiver.h"
#include "mocap/io/line_reader.h"
#include "mocap/link/auth.h"
#include "mocap/command_ack_t.hpp"
#include "mocap/command_t.hpp"
#include "mocap/common/channels.h"
#include "mocap/common/flags.h"

using namespace mocap;

namespace {
struct Acks {
  int64_t id = 0;
  std::string wearer;  // the target ("" = every wearer)
  int ok = 0, failed = 0, ignored = 0;
  std::set<std::pair<std::string, std::string>> seen;  // (node, wearer) answers counted
  link::MessageAuth* auth = nullptr;
  int unauthenticated = 0;
  void Handle(const lcm::ReceiveBuffer* rb, const std::string& channel) {
    size_t size = rb->data_size;
    if (auth && !auth->Unwrap(channel, static_cast<const uint8_t*>(rb->data), rb->data_size, &size)) {
      ++unauthenticated;  // with a site key, an answer without a valid MAC is a stranger's
      return;
    }
    command_ack_t ack;
    if (!DecodeLcm(&ack, rb->data, size)) return;  // not an acknowledgement we can read
    const command_ack_t* a = &ack;
    if (a->command_id != id) return;
    // An answer for another wearer than the one commanded, or a second answer from the same
    // process for the same wearer (a repeat, or a forgery), does not count.
    if ((!wearer.empty() && a->wearer != wearer) || !seen.emplace(a->node, a->wearer).second) {
      ++ignored;
      return;
    }
    (a->ok ? ok : failed)++;
    std::printf("%s %s [%s]: %s\n", a->ok ? "ok" : "FAILED", a->node.c_str(), a->wearer.c_str(), a->message.c_str());
  }
};
}  // namespace

int main(int argc, char** argv) {
  std::string lcm_url, wearer, argument, prefix;
  double timeout = 2.0;
  int expect = 1;
    FlagParser flags("mocap-cmd",
                   "Sends a command on MOCAP/CMD and prints the answers from MOCAP/CMD_ACK.\n"
                   "COMMAND is one of:\n"
                   "  capture-reference-pose  the wearer stands in the reference pose now (argument: facing heading, deg)\n"
                   "  align-heading           the wearer faces the given heading now (argument: deg)\n"
                   "  reset-filters           restart the attitude filters\n"
                   "  set-origin-here         positioning: the next good fix becomes the site origin\n"
                   "  mag-set-reset           sensors: magnetometer set/reset pulse\n"
                   "  save-state              save filter state (argument: file)\n"
                   "An answer counts once per (process, wearer), and only for the wearer commanded; anyone on the\n"
                   "network who sees the command can still forge an answer, unless the site runs with a key (--key).");
  flags.SetUsage("mocap-cmd COMMAND [options]");
  flags.AddExit(exit_code::kOk, "at least --expect answers said ok within --timeout");
  flags.AddExit(exit_code::kFailure, "fewer answers, or a refusal");
  flags.AddExit(exit_code::kUsage, "bad flags");
  flags.AddString("lcm-url", 'l', &lcm_url, "URL", "LCM URL (default $LCM_DEFAULT_URL)");
  flags.AddString("wearer", 'w', &wearer, "NAME", "target wearer (default: every wearer)");
  flags.AddString("argument", 'a', &argument, "TEXT", "command argument");
  flags.AddString("prefix", 0, &prefix, "TEXT", "channel prefix");
  std::string key_file;
  flags.AddString("key", 'k', &key_file, "FILE",
                  "the site key (a file of mode 0600): the command carries a MAC (daemons with a key refuse commands "
                  "without one) and only answers with a valid MAC count");
  flags.AddDouble("timeout", 't', &timeout, "seconds to wait for answers");
  flags.AddInt("expect", 0, &expect, "answers needed for success");
  int8_t code = 0;
  try {
    const auto pos = flags.ParseOrExit(argc, argv);
    if (pos.size() != 1) throw FlagError("give exactly one COMMAND (see --help)");
    const std::string c = pos[0];
    code = c == "capture-reference-pose" ? command_t::CMD_CAPTURE_REFERENCE_POSE
           : c == "align-heading"        ? command_t::CMD_ALIGN_HEADING
           : c == "reset-filters"        ? command_t::CMD_RESET_FILTERS
           : c == "set-origin-here"      ? command_t::CMD_SET_ORIGIN_HERE
           : c == "mag-set-reset"        ? command_t::CMD_MAG_SET_RESET
           : c == "save-state"           ? command_t::CMD_SAVE_STATE
                                         : 0;
    if (!code) throw FlagError("unknown command '" + c + "' (see --help)");
    if (!wearer.empty() && !channels::IsValidWearerName(wearer)) throw FlagError("--wearer: bad name '" + wearer + "'");
  } catch (const std::exception& e) {
    std::cerr << "mocap-cmd: " << e.what() << "\n";
    return 2;
  }
  lcm_url = io::LcmUrlOrDefault(lcm_url);
  lcm::LCM lcm(lcm_url);
  if (!lcm.good()) {
    std::cerr << "mocap-cmd: cannot open LCM " << lcm_url << "\n";
    return 1;
  }
  link::MessageAuth auth;
  if (!key_file.empty()) {
    try {
      char host[256] = {};
      gethostname(host, sizeof host - 1);  // (operators on several machines: a sender id each)
      auth = link::MessageAuth(link::ParseSiteKey(io::ReadSecretFile(key_file)), std::string("mocap-cmd/") + host,
                               static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                                         std::chrono::system_clock::now().time_since_epoch())
                                                         .count()));
    } catch (const std::exception& e) {
      std::cerr << "mocap-cmd: --key: " << e.what() << "\n";
      return 2;
    }
  }
  Acks acks;
  acks.auth = auth.enabled() ? &auth : nullptr;
  // A random id (62 bits): an answer must name it, so a stale or blind forgery does not count.
  std::random_device rd;
  acks.id = static_cast<int64_t>((uint64_t{rd()} << 32 | rd()) >> 2);
  acks.wearer = wearer;
  // The answers: on udpm:// read from the group with recvmmsg (a busy site's samples would flood
  // LCM's subscription queue and could drop them); else through LCM.
  const std::string ack_channel = channels::CommandAck(prefix);
  io::UdpmAddress ua;
  std::unique_ptr<io::UdpmReceiver> rx;
  try {
    if (io::ParseUdpmUrl(lcm_url, &ua)) {
      if (ua.recv_buf_size == 0) ua.recv_buf_size = 4 << 20;
      rx = std::make_unique<io::UdpmReceiver>(ua);
    }
  } catch (const std::exception& e) {
    std::cerr << "mocap-cmd: " << e.what() << "\n";
    return 1;
  }
  if (!rx) lcm.subscribe(ack_channel, &Acks::Handle, &acks);
  const io::UdpmReceiver::Handler on_datagram = [&](const std::string& ch, const uint8_t* data, int size) {
    if (ch != ack_channel) return;
    lcm::ReceiveBuffer rb{const_cast<uint8_t*>(data), static_cast<uint32_t>(size), 0};
    acks.Handle(&rb, ch);
  };
  command_t cmd;
  cmd.utime = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  cmd.command_id = acks.id;
  cmd.wearer = wearer;
  cmd.command = code;
  cmd.argument = argument;
  const std::string cmd_bytes = auth.Encode(channels::Command(prefix), cmd);
  lcm.publish(channels::Command(prefix), cmd_bytes.data(), static_cast<unsigned>(cmd_bytes.size()));
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  while (std::chrono::steady_clock::now() < end && acks.ok < expect) {
    if (!rx) {
      lcm.handleTimeout(50);
      continue;
    }
    pollfd p{rx->fd(), POLLIN, 0};
    if (poll(&p, 1, 50) > 0) rx->Drain(on_datagram, 100000);
  }
  if (acks.ok < expect) {
    std::fprintf(stderr,
                 "mocap-cmd: %d of %d answers ok within %.1f s (%d ignored: another wearer's or repeated; %d without a "
                 "valid MAC)\n",
                 acks.ok, expect, timeout, acks.ignored, acks.unauthenticated);
    return 1;
  }
  return 0;
}
