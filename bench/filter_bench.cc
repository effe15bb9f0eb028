// Cost of one filter update (Google Benchmark). Input: a whole real BROAD
// trial (06, 56380 samples) when ../shared/data/broad is there (or MOCAP_BROAD_DIR), else a synthetic motion with
// realistic noise; cycled, so branches behave as on real data.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <random>
#include <vector>

#include "gbench_main.h"
#include "mocap/fusion/attitude_estimator.h"
#include "mocap/fusion/gauss_newton_filter.h"
#include "mocap/io/line_reader.h"
#include "mocap/common/csv.h"

using namespace mocap;
using namespace mocap::fusion;

namespace {

struct In {
  Vec3 g, a, m;
};

constexpr size_t kN = 65536;  // synthetic length; a BROAD trial is used whole

std::vector<In> LoadBroad() {
  std::vector<In> out;
  const char* env = std::getenv("MOCAP_BROAD_DIR");
  const std::string dir = env ? env : "../shared/data/broad";
  try {
    io::LineReader r(dir + "/06_undisturbed_fast_rotation_A.csv.gz");
    std::string line, err;
    r.Next(&line);
    double v[10];
    while (r.Next(&line))
      if (csv::ParseNumbers(line, 10, v, &err)) out.push_back({{v[1], v[2], v[3]}, {v[4], v[5], v[6]}, {v[7], v[8], v[9]}});
  } catch (const std::exception&) {
    out.clear();
  }
  return out;
}

const std::vector<In>& Inputs() {
  static const std::vector<In> v = [] {
    std::vector<In> out = LoadBroad();
    if (!out.empty()) {
      std::fprintf(stderr, "input: BROAD trial 06 (real data)\n");
      return out;
    }
    std::fprintf(stderr, "input: synthetic motion\n");
    std::mt19937 rng(1);
    std::normal_distribution<double> n(0, 1);
    Quat q = Quat::Identity();
    const double dt = 0.0035;
    for (size_t i = 0; i < kN; ++i) {
      const double t = i * dt;
      const Vec3 w{2.0 * std::sin(1.3 * t), 1.5 * std::cos(0.7 * t), 0.8 * std::sin(2.1 * t)};
      q = Normalized(q * FromRotationVector(dt * w));
      const Vec3 a = RotateInverse(q, Vec3{0, 0, -9.81} + 0.05 * Vec3{n(rng), n(rng), n(rng)});
      const Vec3 m = RotateInverse(q, {20, 0, 45});
      out.push_back({w + 0.01 * Vec3{n(rng), n(rng), n(rng)}, a, m});
    }
    return out;
  }();
  return v;
}

// Cost reference: a fixed-gain, Mahony-style complementary filter (proportional-integral
// feedback of the cross products between measured and predicted gravity and field directions),
// the cost class of the fastest public AHRS filters. Written here from the method's equations
// for timing only; it is not one of mocap's filters.
class ReferenceComplementary {
 public:
  void Update(Vec3 g, Vec3 a, Vec3 m, double dt) {
    const double an = Norm(a);
    if (an == 0) return;
    a = a / an;
    const Vec3 v = RotateInverse(q_, {0, 0, -1});  // predicted specific-force direction (NED up)
    Vec3 e = Cross(a, v);
    if (IsFinite(m)) {
      const Vec3 mu = Normalized(m);
      const Vec3 h = Rotate(q_, mu);
      const Vec3 b{std::sqrt(h.x * h.x + h.y * h.y), 0.0, h.z};
      e += Cross(mu, RotateInverse(q_, b));
    }
    integral_ += (ki_ * dt) * e;
    const Vec3 w = g + kp_ * e + integral_;
    q_ = q_ + (0.5 * dt) * (q_ * Quat{0, w.x, w.y, w.z});
    q_ = Normalized(q_);
  }

 private:
  Quat q_;
  Vec3 integral_;
  double kp_ = 1.0, ki_ = 0.01;
};

template <class F>
void Loop(benchmark::State& state, F& f, bool six_d) {
  const auto& in = Inputs();
  size_t i = 0;
  const Vec3 nan3{NAN, NAN, NAN};
  for (auto _ : state) {
    const In& x = in[i];
    f.Update(x.g, x.a, six_d ? nan3 : x.m, 0.0035);
    benchmark::DoNotOptimize(f);
    if (++i == in.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_Estimator9D(benchmark::State& s) {
  AttitudeEstimator f;
  Loop(s, f, false);
}
void BM_Estimator6D(benchmark::State& s) {
  AttitudeEstimator f;
  Loop(s, f, true);
}
void BM_PaperReduced9D(benchmark::State& s) {
  GaussNewtonFilter f;
  Loop(s, f, false);
}
void BM_PaperFull9D(benchmark::State& s) {
  GaussNewtonParams p;
  p.form = GaussNewtonParams::Form::kFull;
  GaussNewtonFilter f(p);
  Loop(s, f, false);
}

}  // namespace

void BM_Reference9D(benchmark::State& s) {
  ReferenceComplementary f;
  Loop(s, f, false);
}

BENCHMARK(BM_Reference9D);
BENCHMARK(BM_Estimator9D);
BENCHMARK(BM_Estimator6D);
BENCHMARK(BM_PaperReduced9D);
BENCHMARK(BM_PaperFull9D);
// The shared line reader on one line of N MiB (then a short one): linear in N (each byte is
// searched for '\n' once); the reader refuses lines over 16 MiB, so 16 is the largest.
void BM_LineReaderLongLine(benchmark::State& st) {
  const size_t n = static_cast<size_t>(st.range(0)) << 20;
  char tmpl[] = "/tmp/mocap_bench_line_XXXXXX";
  const int fd = mkstemp(tmpl);
  {
    const std::string line(n - 1, 'x');
    if (write(fd, line.data(), line.size()) != static_cast<ssize_t>(line.size()) || write(fd, "\nend\n", 5) != 5) std::abort();
    close(fd);
  }
  for (auto _ : st) {
    mocap::io::LineReader r(tmpl);
    std::string l;
    size_t total = 0;
    while (r.Next(&l)) total += l.size();
    benchmark::DoNotOptimize(total);
  }
  st.SetBytesProcessed(static_cast<int64_t>(st.iterations()) * static_cast<int64_t>(n));
  unlink(tmpl);
}
BENCHMARK(BM_LineReaderLongLine)->Arg(1)->Arg(4)->Arg(15)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  return mocap::bench::GoogleBenchmarkMain(argc, argv, "mocap-bench-filter",
                                           "The cost of one update of each attitude filter (Google Benchmark), on a\n"
                                           "real BROAD trial when ../shared/data/broad (or $MOCAP_BROAD_DIR) is there.",
                                           [](mocap::FlagParser&) {});
}
