// mocap-import's library: finding a trial's devices, naming segments, mapping files (mocap's and
// OpenSense's), the assignment's errors, and the log it writes (x-IMU3 session and Xsens trial in
// tests/data).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <string>

#include "mocap/common/channels.h"
#include "mocap/common/lcm_decode.h"
#include "mocap/io/lcm_log.h"
#include "mocap/io/line_reader.h"
#include "mocap/marg_sample_t.hpp"
#include "mocap/ops/recording_import.h"
#include "mocap/segment_orientation_t.hpp"

using namespace mocap;

namespace {

const std::string kXio = std::string(MOCAP_TEST_DATA_DIR) + "/xio_lower_body";
const std::string kXsens = std::string(MOCAP_TEST_DATA_DIR) + "/xsens";

std::string TempDir() {
  static std::string dir = [] {
    char tmpl[] = "/tmp/mocap_import_test_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return dir;
}

TEST(RecordingImport, FindsTheXioDevicesWithTheirNamesAndSerials) {
  const ops::Trial t = ops::FindXioTrial(kXio);
  EXPECT_EQ(t.kind, "xio");
  ASSERT_EQ(t.devices.size(), 7u);
  std::map<std::string, std::string> by_id;
  for (const auto& d : t.devices) by_id[d.id] = d.name;
  EXPECT_EQ(by_id["64F0EBCE"], "Left Foot");
  EXPECT_EQ(by_id["64F0EDBF"], "pelvis");
  EXPECT_EQ(by_id["64F61C2E"], "Right Upper Leg");
  // Command.json: {"time":"2023-09-16 02:06:25"}
  EXPECT_EQ(t.clock_set_utime, int64_t{1694829985} * 1000000);
  EXPECT_THROW(ops::FindXioTrial(kXsens), std::runtime_error);  // no device folder in it
  EXPECT_THROW(ops::FindXioTrial("/nonexistent/folder"), std::runtime_error);
}

TEST(RecordingImport, FindsAnXsensTrialByItsPrefix) {
  const ops::Trial t = ops::FindXsensTrial(kXsens + "/MT46_01-000");
  ASSERT_EQ(t.devices.size(), 2u);
  EXPECT_EQ(t.devices[0].id, "00B42D4D");
  EXPECT_EQ(t.devices[1].id, "00B42D4E");
  EXPECT_EQ(ops::FindXsensTrial(kXsens + "/MT46_01-000_").devices.size(), 2u);  // a trailing '_' is fine
  EXPECT_THROW(ops::FindXsensTrial(kXsens + "/MT46_01"), std::runtime_error);   // not a whole prefix
}

TEST(RecordingImport, NamesSegmentsAsOtherSystemsWriteThem) {
  const std::map<std::string, Segment> want = {
      {"l_thigh", Segment::kLeftThigh},        {"Left Upper Leg", Segment::kLeftThigh},
      {"Right Lower Leg", Segment::kRightShank}, {"right shin", Segment::kRightShank},
      {"pelvis", Segment::kPelvis},            {"Pelvis", Segment::kPelvis},
      {"femur_l_imu", Segment::kLeftThigh},    {"tibia_r_imu", Segment::kRightShank},
      {"calcn_l_imu", Segment::kLeftFoot},     {"torso_imu", Segment::kChest},
      {"humerus_r_imu", Segment::kRightUpperArm}, {"radius_l_imu", Segment::kLeftForearm},
      {"hand_r_imu", Segment::kRightHand},     {"Left Forearm", Segment::kLeftForearm},
      {"LEFT-FOOT", Segment::kLeftFoot},       {"head", Segment::kHead},
  };
  for (const auto& [name, seg] : want) {
    const auto s = ops::SegmentFromBodyName(name);
    ASSERT_TRUE(s.has_value()) << name;
    EXPECT_EQ(*s, seg) << name;
  }
  for (const char* bad : {"", "foot", "left right foot", "elbow_l", "knee", "Left Upper Leg 2x"})
    EXPECT_FALSE(ops::SegmentFromBodyName(bad).has_value()) << bad;
}

TEST(RecordingImport, ReadsMocapAndOpenSenseMappings) {
  const auto m = ops::ParseDeviceMap("# devices\n64f0ebce = l_foot\n_00B421E6 = calcn_r_imu\nLeft Upper Leg = r_thigh\n", "m.map");
  EXPECT_EQ(m.at("64F0EBCE"), Segment::kLeftFoot);
  EXPECT_EQ(m.at("00B421E6"), Segment::kRightFoot);
  EXPECT_EQ(m.at("LEFT UPPER LEG"), Segment::kRightThigh);
  try {
    ops::ParseDeviceMap("64F0EBCE = l_fot\n", "m.map");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("m.map:1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("l_fot"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ops::ParseDeviceMap("no equals sign\n", "m.map"), std::invalid_argument);
  // OpenSense's own file: the commented-out torso sensor is not mapped.
  const auto x = ops::ParseDeviceMap(io::ReadFile(kXsens + "/myIMUMappings_complexTasks.xml"), "mappings.xml");
  EXPECT_EQ(x.size(), 7u);
  EXPECT_EQ(x.at("00B4226B"), Segment::kPelvis);
  EXPECT_EQ(x.at("00B4227D"), Segment::kRightShank);
  EXPECT_EQ(x.at("00B421EE"), Segment::kLeftThigh);
  EXPECT_EQ(x.at("00B421EF"), Segment::kRightFoot);
  EXPECT_EQ(x.count("00B42268"), 0u);
  EXPECT_THROW(ops::ParseDeviceMap("<XsensDataReaderSettings></XsensDataReaderSettings>", "x.xml"), std::invalid_argument);
}

TEST(RecordingImport, AssignsByMappingThenByNameAndRefusesAmbiguity) {
  const ops::Trial xio = ops::FindXioTrial(kXio);
  std::vector<std::string> unmapped, unused;
  auto a = ops::AssignSegments(xio, {}, &unmapped, &unused);
  EXPECT_EQ(a.size(), 7u);
  EXPECT_TRUE(unmapped.empty());
  // A mapping entry wins over the name; an entry for no device is reported.
  a = ops::AssignSegments(xio, {{"64F0EBCE", Segment::kLeftHand}, {"DEADBEEF", Segment::kHead}}, &unmapped, &unused);
  for (const auto& d : a)
    if (d.device.id == "64F0EBCE") {
      EXPECT_EQ(d.segment, Segment::kLeftHand);
      EXPECT_EQ(d.how, "mapping");
    }
  ASSERT_EQ(unused.size(), 1u);
  EXPECT_EQ(unused[0], "DEADBEEF");
  // Two devices on one segment.
  try {
    ops::AssignSegments(xio, {{"64F0EBCE", Segment::kPelvis}}, nullptr, nullptr);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pelvis"), std::string::npos) << e.what();
  }
  // Xsens devices have no names: without a mapping nothing maps, and the error names them.
  const ops::Trial xs = ops::FindXsensTrial(kXsens + "/MT46_01-000");
  try {
    ops::AssignSegments(xs, {}, nullptr, nullptr);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("00B42D4D"), std::string::npos) << e.what();
  }
  unmapped.clear();
  a = ops::AssignSegments(xs, {{"00B42D4E", Segment::kLeftShank}}, &unmapped, nullptr);
  ASSERT_EQ(a.size(), 1u);
  ASSERT_EQ(unmapped.size(), 1u);
  EXPECT_EQ(unmapped[0], "00B42D4D");
}

TEST(RecordingImport, WritesTheDaemonsSamplesMergedInTimeWithTheDevicesAhrs) {
  const ops::Trial t = ops::FindXioTrial(kXio);
  const auto a = ops::AssignSegments(t, {}, nullptr, nullptr);
  ops::ImportOptions o;
  o.wearer = "walker";
  const std::string out = TempDir() + "/xio.lcmlog";
  int progress = 0;
  o.progress = [&](int done, int total) {
    EXPECT_EQ(total, 7);
    progress = done;
  };
  const ops::ImportResult r = ops::ImportTrial(t, a, o, out);
  EXPECT_EQ(progress, 7);
  ASSERT_EQ(r.devices.size(), 7u);
  int64_t samples = 0, refs = 0;
  for (const auto& d : r.devices) {
    EXPECT_GT(d.samples, 890) << d.sensor_id;  // ~18.6 s at 50 Hz
    EXPECT_EQ(d.references, d.samples) << d.sensor_id;
    EXPECT_NEAR(d.rate_hz, 50, 1) << d.sensor_id;
    EXPECT_EQ(d.malformed, 0) << d.sensor_id;
    EXPECT_EQ(d.sensor_id, "xio-" + d.assignment.device.id);
    samples += d.samples, refs += d.references;
  }
  EXPECT_EQ(r.events, samples + refs);
  EXPECT_EQ(r.first_utime, t.clock_set_utime);  // the trial's first sample at the time the GUI set
  EXPECT_NEAR(1e-6 * static_cast<double>(r.last_utime - r.first_utime), 18.6, 0.1);

  io::LcmLogReader log(out);
  io::LogEvent ev;
  int64_t n = 0, last_ts = 0, marg = 0, ref = 0;
  std::map<std::string, int64_t> last_seq;
  while (log.Next(&ev)) {
    ++n;
    EXPECT_GE(ev.timestamp, last_ts);  // merged in time
    last_ts = ev.timestamp;
    channels::SegmentChannel sc;
    ASSERT_TRUE(channels::ParseSegmentChannel(ev.channel, &sc)) << ev.channel;
    EXPECT_EQ(sc.wearer, "walker");
    if (sc.kind == "MARG") {
      marg_sample_t m;
      ASSERT_TRUE(DecodeLcm(&m, ev.data.data(), ev.data.size()));
      EXPECT_EQ(m.utime, ev.timestamp);
      EXPECT_EQ(m.segment, static_cast<int8_t>(sc.segment));
      EXPECT_EQ(m.seq, last_seq.count(ev.channel) ? last_seq[ev.channel] + 1 : 0);
      last_seq[ev.channel] = m.seq;
      // Standing still at the start: the accelerometer reads ~1 g, in m/s^2.
      if (m.seq == 10) {
        EXPECT_NEAR(std::sqrt(m.accel[0] * m.accel[0] + m.accel[1] * m.accel[1] + m.accel[2] * m.accel[2]), 9.81, 0.3);
      }
      EXPECT_EQ(m.flags & marg_sample_t::FLAG_UNCALIBRATED, 0);
      ++marg;
    } else {
      ASSERT_EQ(sc.kind, "REF");
      segment_orientation_t q;
      ASSERT_TRUE(DecodeLcm(&q, ev.data.data(), ev.data.size()));
      EXPECT_NEAR(q.q_wsensor[0] * q.q_wsensor[0] + q.q_wsensor[1] * q.q_wsensor[1] + q.q_wsensor[2] * q.q_wsensor[2] +
                      q.q_wsensor[3] * q.q_wsensor[3], 1.0, 1e-9);
      ++ref;
    }
  }
  EXPECT_FALSE(log.damaged());
  EXPECT_EQ(n, r.events);
  EXPECT_EQ(marg, samples);
  EXPECT_EQ(ref, refs);
}

TEST(RecordingImport, AnXsensTrialWithAStartTimeAndAMagnetometerCalibration) {
  const ops::Trial t = ops::FindXsensTrial(kXsens + "/MT46_01-000");
  const auto a = ops::AssignSegments(t, {{"00B42D4D", Segment::kLeftThigh}, {"00B42D4E", Segment::kLeftShank}}, nullptr, nullptr);
  ops::ImportOptions o;
  o.start_utime = int64_t{1700000000} * 1000000;
  const std::string out = TempDir() + "/xsens.lcmlog";
  const ops::ImportResult r = ops::ImportTrial(t, a, o, out);
  ASSERT_EQ(r.devices.size(), 2u);
  EXPECT_EQ(r.first_utime, o.start_utime);
  for (const auto& d : r.devices) {
    EXPECT_GT(d.samples, 0);
    EXPECT_EQ(d.references, d.samples);  // the exports have Quat columns
    EXPECT_EQ(d.calibration, "");
  }
  // A calibration of another source is refused, naming the file.
  const std::string cal = TempDir() + "/bad.cal";
  io::WriteFile(cal, "sensor_id = xsens-00B42D4D\nsource = six-position\n");
  o.calibration["xsens-00B42D4D"] = cal;
  EXPECT_THROW(ops::ImportTrial(t, a, o, out), std::invalid_argument);
}

}  // namespace
