// mocap-bench-link: the site key's cost per message (Google Benchmark): signing and verifying an
// LCM message the size of a MARG sample (~130 B) and of a posture (~2 KB), on one core; and what
// it adds to mocap-fusiond: its node (FusionNode, in-process, on an injected clock) taking 100
// wearers x 15 sensors' MARG samples at 100 Hz, without and with the key (BM_FusiondRound: one
// round = 10 ms of the site, 1500 messages; the messages are made and signed outside the timing).
#include <benchmark/benchmark.h>
#include <sys/stat.h>

#include <cmath>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <memory>

#include "fusion_node.h"
#include "gbench_main.h"
#include "mocap/common/channels.h"
#include "mocap/link/auth.h"
#include "mocap/marg_sample_t.hpp"

namespace {

mocap::link::SiteKey Key(int64_t mac) {
  mocap::link::SiteKey k;
  for (size_t i = 0; i < k.bytes.size(); ++i) k.bytes[i] = static_cast<uint8_t>(i * 13 + 1);
  k.mac = mac == 0 ? mocap::link::Mac::kSipHash : mocap::link::Mac::kBlake2b;
  return k;
}
std::string Label(const benchmark::State& st) {
  return std::to_string(st.range(0)) + " B " + mocap::link::MacName(Key(st.range(1)).mac);
}

void BM_Sign(benchmark::State& st) {
  mocap::link::Signer s(Key(st.range(1)), 1, 1);
  const std::string payload(static_cast<size_t>(st.range(0)), 'x');
  for (auto _ : st) benchmark::DoNotOptimize(s.Sign("MOCAP/ann/l_shank/MARG", payload));
  st.SetLabel(Label(st));
}

void BM_Verify(benchmark::State& st) {
  mocap::link::Signer s(Key(st.range(1)), 1, 1);
  mocap::link::Verifier v(Key(st.range(1)));
  const std::string payload(static_cast<size_t>(st.range(0)), 'x');
  // Fresh messages (a replay would stop at the window), signed outside the timing.
  std::vector<std::string> msgs;
  for (int i = 0; i < 4096; ++i) msgs.push_back(s.Sign("MOCAP/ann/l_shank/MARG", payload));
  size_t i = 0, n = 0;
  for (auto _ : st) {
    if (i == msgs.size()) {
      st.PauseTiming();
      for (auto& m : msgs) m = s.Sign("MOCAP/ann/l_shank/MARG", payload);
      i = 0;
      st.ResumeTiming();
    }
    const std::string& m = msgs[i++];
    benchmark::DoNotOptimize(v.Verify("MOCAP/ann/l_shank/MARG", reinterpret_cast<const uint8_t*>(m.data()), m.size(), &n));
  }
  st.SetLabel(Label(st));
}

// 100 wearers x 15 sensors, standing still (the filters' full work per sample all the same).
// Arg: 0 no key, 1 the site key with siphash (the default), 2 with blake2b.
void BM_FusiondRound(benchmark::State& st) {
  using namespace mocap;
  const bool auth = st.range(0) != 0;
  constexpr int kWearers = 100;
  const std::string key_file = "/tmp/mocap_bench_link_key";
  const std::string key_text = std::string(st.range(0) == 2 ? "blake2b " : "siphash ") +
                               "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";
  {
    std::ofstream(key_file) << key_text << "\n";
    chmod(key_file.c_str(), 0600);
  }
  struct Clock : fusion::NodeClock {
    int64_t now = 1'700'000'000'000'000;
    int64_t Wall() const override { return now; }
    int64_t Mono() const override { return now; }
  } clock;
  fusion::FusionConfig fc;
  for (int w = 0; w < kWearers; ++w) fc.wearers.push_back("w" + std::to_string(w));
  if (auth) fc.auth_key_file = key_file;
  fc.Validate();
  lcm::LCM lcm("memq://");
  fusion::FusionNode node(fc, &lcm, &clock);
  node.SetSink([](const std::string&, const void*, int) {});
  struct Sensor {
    std::string channel, id;
    int8_t segment;
    std::unique_ptr<link::Signer> signer;
  };
  std::vector<Sensor> sensors;
  for (int w = 0; w < kWearers; ++w)
    for (int s = 0; s < body::kSegments; ++s) {
      const std::string wearer = "w" + std::to_string(w);
      sensors.push_back({channels::Marg(wearer, static_cast<Segment>(s)), wearer + "-" + std::to_string(s), static_cast<int8_t>(s),
                         std::make_unique<link::Signer>(link::ParseSiteKey(key_text),
                                                        1000 + sensors.size(), 1)});
    }
  std::vector<std::string> round(sensors.size());
  int64_t k = 0;
  marg_sample_t m{};
  auto make = [&] {
    for (size_t i = 0; i < sensors.size(); ++i) {
      const Sensor& sn = sensors[i];
      m.utime = clock.now;
      m.seq = k;
      m.sensor_id = sn.id;
      m.wearer = sn.channel.substr(6, sn.channel.find('/', 6) - 6);
      m.segment = sn.segment;
      m.gyro[0] = 0.001 * std::sin(0.01 * k), m.gyro[1] = 0.002, m.gyro[2] = -0.001;
      m.accel[0] = 0.05, m.accel[1] = -0.02, m.accel[2] = 9.81;
      m.mag[0] = 18, m.mag[1] = 1.5, m.mag[2] = 45;
      m.temperature = 25;
      std::string b(static_cast<size_t>(m.getEncodedSize()), '\0');
      m.encode(b.data(), 0, static_cast<int>(b.size()));
      round[i] = auth ? sn.signer->Sign(sn.channel, b) : b;
    }
  };
  for (auto _ : st) {
    st.PauseTiming();
    clock.now += 10000;
    ++k;
    make();
    st.ResumeTiming();
    for (size_t i = 0; i < sensors.size(); ++i) node.Deliver(sensors[i].channel, round[i].data(), static_cast<int>(round[i].size()));
    node.Advance();
  }
  st.SetItemsProcessed(st.iterations() * static_cast<int64_t>(sensors.size()));
  st.SetLabel(!auth ? "without a key" : st.range(0) == 1 ? "with the site key, siphash" : "with the site key, blake2b");
}

}  // namespace

BENCHMARK(BM_FusiondRound)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Sign)->ArgsProduct({{130, 2000}, {0, 1}});
BENCHMARK(BM_Verify)->ArgsProduct({{130, 2000}, {0, 1}});
int main(int argc, char** argv) {
  return mocap::bench::GoogleBenchmarkMain(argc, argv, "mocap-bench-link",
                                           "The site key's cost (Google Benchmark): sign and verify one LCM message\n"
                                           "of a MARG sample's size and of a posture's.",
                                           [](mocap::FlagParser&) {});
}
