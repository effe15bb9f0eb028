// Calibration against the simulator: the guided procedure run over a simulated session recovers
// the injected offsets and scales; degenerate captures are refused; the file format round-trips.
#include <gtest/gtest.h>

#include <cmath>

#include "mocap/sensor/calibration.h"
#include "mocap/sensor/calibration_fit.h"
#include "mocap/sensor/calibration_procedure.h"
#include "mocap/sensor/line_protocol.h"
#include "mocap/sensor/motion.h"
#include "mocap/sensor/simulator.h"

namespace mocap::sensor {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct Outcome {
  CalibrationProcedure proc;
  std::vector<ProcedureEvent> events;
};

Outcome RunSession(const Motion& motion, const SimulatorConfig& cfg, ProcedureOptions opt, double rate = 100) {
  MargSimulator sim(motion, cfg);
  opt.lsb = cfg.errors.lsb;
  Outcome o{CalibrationProcedure(opt), {}};
  for (auto& e : o.proc.Start()) o.events.push_back(e);
  for (long i = 0; i * (1.0 / rate) <= motion.duration() + 5 && !o.proc.finished() && !o.proc.failed(); ++i) {
    const double t = i / rate;
    for (auto& e : o.proc.Feed(t, sim.Sample(t, rate))) o.events.push_back(e);
  }
  return o;
}

Mat3 Sensitivity(const TriadErrors& e) { return e.Sensitivity(); }

// max |(cal.matrix * C) - I|: the residual scale/misalignment after calibration.
double ResidualScale(const TriadCalibration& cal, const Mat3& C) {
  double worst = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double v = 0;
      for (int k = 0; k < 3; ++k) v += cal.matrix.m[r][k] * C.m[k][c];
      worst = std::max(worst, std::fabs(v - (r == c ? 1.0 : 0.0)));
    }
  return worst;
}

TEST(Calibration, GuidedSessionRecoversInjectedErrors) {
  // Five boards with different random errors (+-1.5% scale, 0.5 deg misalignment, offsets of
  // 0.8 deg/s and 0.3 m/s^2, 20 uT hard iron, 3% soft iron). Required: offsets within 1% of range,
  // scales within 0.5%; measured here far tighter (see the note at the end).
  const auto session = SegmentedMotion::CalibrationSession();
  for (uint64_t board = 1; board <= 5; ++board) {
    SimulatorConfig cfg;
    cfg.errors = ErrorModel::LowCostMems(board);
    cfg.errors.gyro.bias_walk = 0;
    cfg.seed = 100 + board;
    ProcedureOptions opt;
    opt.field_strength_uT = cfg.site.strength_uT;
    auto o = RunSession(session, cfg, opt);
    ASSERT_TRUE(o.proc.finished()) << "board " << board << ": " << (o.events.empty() ? "" : o.events.back().text);
    const Calibration& c = o.proc.result();
    const auto& e = cfg.errors;
    // Gyro: offset (rad/s) within 1% of the 2000 deg/s range, scale within 0.5%.
    EXPECT_LT(Norm(c.gyro.offset - e.gyro.offset), 0.01 * e.gyro.range) << board;
    EXPECT_LT(Norm(c.gyro.offset - e.gyro.offset), 0.05 * kDeg) << board;
    EXPECT_LT(ResidualScale(c.gyro, Sensitivity(e.gyro)), 0.005) << board;
    // Accelerometer.
    EXPECT_LT(Norm(c.accel.offset - e.accel.offset), 0.01 * e.accel.range) << board;
    EXPECT_LT(Norm(c.accel.offset - e.accel.offset), 0.02) << board;
    EXPECT_LT(ResidualScale(c.accel, Sensitivity(e.accel)), 0.005) << board;
    // Magnetometer: over the tumble, the corrected reading of the same board without noise matches
    // the true field within 0.5% of |B| (hard and soft iron recovered).
    SimulatorConfig quiet = cfg;
    quiet.errors.mag.noise_density = 0;
    MargSimulator sim(session, quiet);
    double worst = 0;
    for (double t = 100; t < 150; t += 0.05) {
      const RawSample r = sim.Sample(t, 100);
      const Vec3 m = c.mag.Apply(r.mag);
      worst = std::max(worst, Norm(m - sim.TruthAt(t).field) / cfg.site.strength_uT);
    }
    EXPECT_LT(worst, 0.005) << board;
    // The field reference of the session.
    EXPECT_NEAR(c.field_strength_uT, cfg.site.strength_uT, 0.5) << board;
    EXPECT_NEAR(c.field_dip_deg, cfg.site.dip_deg, 0.5) << board;
    EXPECT_EQ(c.quality.at("verdict"), "good") << board;
  }
}

TEST(Calibration, PapersPerAxisProceduresAlsoWork) {
  // Per-axis six-position and max/min: scale within 0.5% on the diagonal, misalignment remains.
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(9);
  cfg.errors.gyro.bias_walk = 0;
  cfg.errors.accel.misalignment = {};
  ProcedureOptions opt;
  opt.accel_full_matrix = false;
  opt.mag_ellipsoid = false;
  auto o = RunSession(SegmentedMotion::CalibrationSession(), cfg, opt);
  ASSERT_TRUE(o.proc.finished());
  const Calibration& c = o.proc.result();
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(c.accel.matrix.m[i][i] * (1 + cfg.errors.accel.scale[i]), 1.0, 0.005);
  EXPECT_LT(Norm(c.accel.offset - cfg.errors.accel.offset), 0.02);
}

TEST(Calibration, MovingDuringAStillCaptureIsRefusedWithWhatToRedo) {
  // The board is nudged (a 20 deg/s wobble) during the first six-position capture.
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(2);
  const Quat up_x = FromTwoVectors({1, 0, 0}, {0, 0, -1});
  SegmentedMotion m(up_x, {{3.0, {}, false}, {0.5, {0, 0.35, 0}, false}, {0.5, {0, -0.35, 0}, false},
                           {10.0, {}, false}});
  ProcedureOptions opt;
  opt.steps = {CalStep::kAccelPosX};
  opt.still_time = 0.5;
  auto o = RunSession(m, cfg, opt);
  bool redo = false;
  for (const auto& e : o.events)
    if (e.kind == ProcedureEvent::kRedo) {
      redo = true;
      EXPECT_NE(e.text.find("moved while it should be still"), std::string::npos) << e.text;
      EXPECT_NE(e.text.find("X-axis up"), std::string::npos) << e.text;
    }
  EXPECT_TRUE(redo);
  EXPECT_TRUE(o.proc.finished()) << "after the wobble the capture is taken again";
}

TEST(Calibration, WrongFaceUpWaitsAndSaysWhatItSees) {
  // +Y up while +X is asked: no capture; one hint naming what the sensor shows.
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(2);
  StaticMotion flat(FromTwoVectors({0, 1, 0}, {0, 0, -1}));
  ProcedureOptions opt;
  opt.steps = {CalStep::kAccelPosX};
  MargSimulator sim(flat, cfg);
  opt.lsb = cfg.errors.lsb;
  CalibrationProcedure p(opt);
  p.Start();
  int hints = 0;
  for (int i = 0; i < 2000; ++i)
    for (const auto& e : p.Feed(i / 100.0, sim.Sample(i / 100.0, 100))) {
      EXPECT_NE(e.kind, ProcedureEvent::kCaptured);
      if (e.kind == ProcedureEvent::kPrompt) {
        ++hints;
        EXPECT_NE(e.text.find("the sensor shows +Y up: Turn the sensor X-axis up"), std::string::npos) << e.text;
      }
    }
  EXPECT_EQ(hints, 1);
  EXPECT_FALSE(p.finished());
  EXPECT_FALSE(p.failed());
}

TEST(Calibration, TooLittleRotationCoverageIsRefused) {
  // Rotating about one axis only: the field sweeps a circle, not a sphere.
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(4);
  SegmentedMotion m(Quat::Identity(), {{2.0, {}, false}, {200.0, {0, 0, 0.5}, false}});
  ProcedureOptions opt;
  opt.steps = {CalStep::kMagRotate};
  opt.max_redo = 2;
  auto o = RunSession(m, cfg, opt);
  EXPECT_TRUE(o.proc.failed());
  bool said = false;
  for (const auto& e : o.events)
    said |= e.text.find("rotation coverage") != std::string::npos || e.text.find("ellipsoid") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(Calibration, WrongTurnAngleIsRefused) {
  SimulatorConfig cfg;
  cfg.errors = ErrorModel::LowCostMems(5);
  SegmentedMotion m(Quat::Identity(), {{6.0, {}, false}, {2.0, {M_PI / 4, 0, 0}, false}, {5.0, {}, false}});
  ProcedureOptions opt;
  opt.steps = {CalStep::kGyroStill, CalStep::kGyroTurnX};
  opt.max_redo = 0;
  auto o = RunSession(m, cfg, opt);
  EXPECT_TRUE(o.proc.failed());
  EXPECT_NE(o.events.back().text.find("turned 9"), std::string::npos) << o.events.back().text;
  EXPECT_NE(o.events.back().text.find("deg, expected 360"), std::string::npos) << o.events.back().text;
}

TEST(CalibrationFile, RoundTripsAndNamesTheBadKey) {
  Calibration c = Calibration::Nominal(CountScale{}, "imu-7");
  c.gyro.offset = {0.01, -0.02, 0.03};
  c.accel.matrix.m[0][1] = 0.004;
  c.mag.offset = {12.5, -3, 7};
  c.field_strength_uT = 49.5;
  c.field_dip_deg = 64.2;
  c.quality["verdict"] = "good";
  const Calibration d = ParseCalibration(FormatCalibration(c));
  EXPECT_EQ(d.sensor_id, "imu-7");
  EXPECT_EQ(d.gyro.offset.y, -0.02);
  EXPECT_EQ(d.accel.matrix.m[0][1], 0.004);
  EXPECT_EQ(d.mag.offset.x, 12.5);
  EXPECT_EQ(d.field_dip_deg, 64.2);
  EXPECT_EQ(d.quality.at("verdict"), "good");
  auto err = [](const std::string& text) {
    try {
      ParseCalibration(text, "x.cal");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string ok = FormatCalibration(c);
  EXPECT_NE(err(ok + "gyro.bogus = 1\n").find("gyro.bogus: unknown key"), std::string::npos);
  EXPECT_NE(err("format = mocap-calibration-1\ngyro.lsb = 0.001\n").find("missing key accel.lsb"), std::string::npos);
  EXPECT_NE(err("format = mocap-calibration-1\ngyro.lsb = abc\n").find("x.cal:2: gyro.lsb"), std::string::npos);
  EXPECT_NE(err(ok + "gyro.matrix = 0 0 0 0 0 0 0 0 0\n").find("given twice"), std::string::npos);
  std::string sing = ok;
  sing.replace(sing.find("gyro.matrix = "), std::string("gyro.matrix = 1 0 0  0 1 0  0 0 1").size(),
               "gyro.matrix = 0 0 0  0 1 0  0 0 1");
  EXPECT_NE(err(sing).find("singular"), std::string::npos) << err(sing);
  // Damaged numbers: NaN, inf, 1e308 matrices, an impossible dip or offset, named by line and key.
  auto with = [&](const std::string& key, const std::string& value) {
    std::string t = ok;
    const size_t at = t.find("\n" + key + " = ") + 1;
    t.replace(at, t.find('\n', at) - at, key + " = " + value);
    return err(t);
  };
  EXPECT_NE(with("gyro.matrix", "nan 0 0  0 1 0  0 0 1").find("gyro.matrix: 'nan' is not a number"), std::string::npos);
  EXPECT_NE(with("accel.offset", "inf 0 0").find("accel.offset: 'inf' is not a number"), std::string::npos);
  EXPECT_NE(with("mag.matrix", "1e308 0 0  0 1 0  0 0 1").find("mag.matrix: entry 1e+308 is not a correction"), std::string::npos)
      << with("mag.matrix", "1e308 0 0  0 1 0  0 0 1");
  EXPECT_NE(with("gyro.offset", "5 0 0").find("beyond any sensor's offset"), std::string::npos);
  EXPECT_NE(with("field.dip_deg", "200").find("field.dip_deg must be in -90..90"), std::string::npos);
  EXPECT_NE(with("field.strength_uT", "-3").find("field.strength_uT must be in 1..1000"), std::string::npos);
  EXPECT_NE(with("gyro.lsb", "1e300").find("gyro.lsb must be in (0, 100]"), std::string::npos);
}

TEST(LineProtocol, RoundTripAndEveryKindOfGarbage) {
  RawSample s;
  s.device_time_us = 123456789;
  for (int i = 0; i < 3; ++i) {
    s.gyro[i] = -100 + i;
    s.accel[i] = 2048 * (i == 2 ? -1 : 0);
    s.mag[i] = 300 - i;
  }
  s.temperature = 31.25f;
  const std::string line = FormatMargLine(s);
  RawSample o;
  ASSERT_EQ(ParseMargLine(line, &o), LineError::kOk) << line;
  EXPECT_EQ(o.device_time_us, s.device_time_us);
  EXPECT_EQ(o.gyro[0], -100);
  EXPECT_EQ(o.mag[2], 298);
  EXPECT_FLOAT_EQ(o.temperature, 31.25f);
  RawSample nomag = s;
  nomag.flags = kRawMagAbsent;
  ASSERT_EQ(ParseMargLine(FormatMargLine(nomag), &o), LineError::kOk);
  EXPECT_TRUE(o.flags & kRawMagAbsent);
  std::string bad_cs = line;
  bad_cs[bad_cs.size() - 3] = bad_cs[bad_cs.size() - 3] == '0' ? '1' : '0';
  EXPECT_EQ(ParseMargLine(bad_cs, &o), LineError::kBadChecksum);
  EXPECT_EQ(ParseMargLine("", &o), LineError::kEmpty);
  EXPECT_EQ(ParseMargLine("\x01\xff garbage", &o), LineError::kNoStart);
  EXPECT_EQ(ParseMargLine(line.substr(0, 20), &o), LineError::kNoChecksum);
  EXPECT_EQ(ParseMargLine(FormatCommand("MARG,1,2,3"), &o), LineError::kFieldCount);
  EXPECT_EQ(ParseMargLine(FormatCommand("MARG,1,2,x,4,5,6,7,8,9,10,20.0"), &o), LineError::kBadNumber);
  EXPECT_EQ(ParseMargLine(FormatCommand("MARG,1,2,40000,4,5,6,7,8,9,10,20.0"), &o), LineError::kOutOfRange);
  EXPECT_EQ(ParseMargLine(std::string(200, 'x'), &o), LineError::kTooLong);
  EXPECT_EQ(FormatCommand("SR"), "$SR*01\r\n");  // 'S' ^ 'R' = 0x53 ^ 0x52
  // Raw CSV line.
  std::string err;
  ASSERT_TRUE(ParseRawCsvLine(FormatRawCsvLine(s), &o, &err)) << err;
  EXPECT_EQ(o.accel[2], -2048);
  EXPECT_FALSE(ParseRawCsvLine("1,2,3", &o, &err));
  EXPECT_FALSE(ParseRawCsvLine("1,2,3,4,5,6,7,8,9,10.5,20", &o, &err));
}

}  // namespace
}  // namespace mocap::sensor
