// The libFuzzer harnesses (fuzz/) run in the ordinary suite, without libFuzzer: each on its seed
// corpus (fuzz/seeds/<harness>/), on every past finding (fuzz/regressions/<harness>/: kept as
// regression tests), and on 3000 deterministic mutations of its seeds. Under -DMOCAP_SANITIZE=
// address,undefined this is a small fuzz run in CI with every check on.
#include <dirent.h>

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#define MOCAP_HARNESSES(X) \
  X(fuzz_lcm_decode)       \
  X(fuzz_udpm)             \
  X(fuzz_lcm_log)          \
  X(fuzz_nmea)             \
  X(fuzz_uwb)              \
  X(fuzz_marg_line)        \
  X(fuzz_csv)              \
  X(fuzz_site_config)      \
  X(fuzz_calibration)      \
  X(fuzz_bvh)              \
  X(fuzz_xsens)             \
  X(fuzz_ximu3) \
  X(fuzz_device_map)

#define DECLARE(h) extern "C" int MocapFuzz_##h(const uint8_t* data, size_t size);
MOCAP_HARNESSES(DECLARE)
#undef DECLARE

namespace {

std::vector<std::vector<uint8_t>> Files(const std::string& dir) {
  std::vector<std::vector<uint8_t>> out;
  DIR* d = opendir(dir.c_str());
  if (!d) return out;
  std::vector<std::string> names;
  while (dirent* e = readdir(d))
    if (e->d_name[0] != '.') names.push_back(e->d_name);
  closedir(d);
  std::sort(names.begin(), names.end());
  for (const auto& n : names) {
    std::ifstream f(dir + "/" + n, std::ios::binary);
    out.emplace_back(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  return out;
}

// libFuzzer-like mutations: flip, insert, erase, overwrite with an interesting value, splice.
std::vector<uint8_t> Mutate(std::vector<uint8_t> v, std::mt19937& rng, const std::vector<std::vector<uint8_t>>& pool) {
  const int n = 1 + static_cast<int>(rng() % 4);
  for (int k = 0; k < n; ++k) {
    const size_t at = v.empty() ? 0 : rng() % v.size();
    switch (rng() % 6) {
      case 0:
        if (!v.empty()) v[at] ^= static_cast<uint8_t>(1u << (rng() % 8));
        break;
      case 1: v.insert(v.begin() + static_cast<long>(at), static_cast<uint8_t>(rng())); break;
      case 2:
        if (!v.empty()) v.erase(v.begin() + static_cast<long>(at), v.begin() + static_cast<long>(std::min(v.size(), at + 1 + rng() % 8)));
        break;
      case 3: {
        const uint8_t interesting[] = {0, 0xff, 0x7f, 0x80, '\n', ',', '*', '$', '=', '#', '.', '-', 'e'};
        if (!v.empty()) v[at] = interesting[rng() % sizeof interesting];
        break;
      }
      case 4:
        for (int j = 0; j < 4 && at + j < v.size(); ++j) v[at + j] = (rng() & 1) ? 0xff : 0;
        break;
      default: {
        const auto& other = pool[rng() % pool.size()];
        if (!other.empty()) {
          const size_t from = rng() % other.size();
          v.insert(v.begin() + static_cast<long>(at), other.begin() + static_cast<long>(from),
                   other.begin() + static_cast<long>(std::min(other.size(), from + 1 + rng() % 64)));
        }
      }
    }
  }
  return v;
}

void RunHarness(const std::string& name, int (*entry)(const uint8_t*, size_t)) {
  const std::string root = MOCAP_FUZZ_DIR;
  auto seeds = Files(root + "/seeds/" + name);
  ASSERT_FALSE(seeds.empty()) << "no seeds in fuzz/seeds/" << name;
  for (const auto& s : seeds) entry(s.data(), s.size());
  for (const auto& r : Files(root + "/regressions/" + name)) entry(r.data(), r.size());
  entry(nullptr, 0);
  std::mt19937 rng(12345);
  for (int i = 0; i < 3000; ++i) {
    const auto m = Mutate(seeds[static_cast<size_t>(i) % seeds.size()], rng, seeds);
    entry(m.data(), m.size());
  }
}

#define TEST_HARNESS(h) \
  TEST(FuzzHarness, h) { RunHarness(#h, &MocapFuzz_##h); }
MOCAP_HARNESSES(TEST_HARNESS)
#undef TEST_HARNESS

}  // namespace
