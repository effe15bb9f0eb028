// NMEA parsing on real receiver logs (gpsd's regression logs) and on broken sentences; the site
// frame against GeographicLib's geodesic.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mocap/io/line_reader.h"
#include "mocap/positioning/nmea.h"
#include "mocap/positioning/site_frame.h"

namespace mocap::positioning {
namespace {

std::vector<GnssFix> ParseFile(const std::string& name, NmeaParser* p) {
  io::LineReader in(std::string(MOCAP_TEST_DATA_DIR) + "/nmea/" + name);
  std::vector<GnssFix> fixes;
  std::string line;
  while (in.Next(&line)) {
    GnssFix f;
    bool have = false;
    p->Feed(line, &f, &have);
    if (have) fixes.push_back(f);
  }
  return fixes;
}

TEST(Nmea, SkytraqStationaryDgpsWithGst) {
  NmeaParser p;
  const auto fixes = ParseFile("skytraq-dgps.log", &p);
  ASSERT_EQ(fixes.size(), 96u);
  EXPECT_EQ(p.counters().bad_checksum, 0);
  EXPECT_EQ(p.counters().no_checksum, 0);
  EXPECT_EQ(p.counters().malformed, 0);
  EXPECT_EQ(p.counters().not_nmea, 7);  // gpsd's comment header
  EXPECT_GT(p.counters().ignored, 0);   // GLL, GSV, ZDA, PSTI
  const SiteFrame site({fixes[0].latitude_deg, fixes[0].longitude_deg, fixes[0].height_m});
  for (size_t i = 0; i < fixes.size(); ++i) {
    const GnssFix& f = fixes[i];
    EXPECT_EQ(f.type, FixType::kDgps);
    EXPECT_EQ(f.gga_quality, 2);
    EXPECT_EQ(f.dgps_station, 0);
    EXPECT_EQ(f.dgps_age_s, -1);  // the field is empty in this log
    EXPECT_GE(f.satellites, 6);
    EXPECT_NEAR(f.latitude_deg, 44.06883, 1e-4);
    EXPECT_NEAR(f.longitude_deg, -121.31448, 1e-4);
    EXPECT_NEAR(f.geoid_separation_m, -20.3, 1e-9);
    EXPECT_NEAR(f.height_m, f.altitude_msl_m - 20.3, 1e-9);
    if (i > 0) {  // GST arrives after the first GGA
      EXPECT_TRUE(f.sigma_from_gst);
      EXPECT_GE(f.sigma_n, 0.2);
      EXPECT_LE(f.sigma_n, 0.5);
      EXPECT_GE(f.sigma_e, 0.3);
      EXPECT_LE(f.sigma_e, 0.6);
      EXPECT_GE(f.sigma_d, 0.8);
      EXPECT_LE(f.sigma_d, 1.4);
      EXPECT_NEAR(f.speed_mps, 0.0, 1e-9);
    }
    const Vec3 p_W = site.Forward({f.latitude_deg, f.longitude_deg, f.height_m});
    EXPECT_LT(std::hypot(p_W.x, p_W.y), 1.62);  // stationary: every fix within 1.61 m of the first
  }
  // UTC from the RMC date: the second fix is 2016-04-07 21:31:22 UTC.
  EXPECT_EQ(fixes[0].utc_us, -1);
  EXPECT_EQ(fixes[1].utc_us, (1459987200LL + 21 * 3600 + 31 * 60 + 22) * 1000000LL);
}

TEST(Nmea, HaicomWalkFromNoFixToAutonomous) {
  NmeaParser p;
  const auto fixes = ParseFile("haicom-305N.log", &p);
  ASSERT_EQ(fixes.size(), 73u);
  int none = 0, autonomous = 0;
  double vmax = 0;
  for (const auto& f : fixes) {
    if (f.type == FixType::kNone) {
      ++none;
      continue;
    }
    ++autonomous;
    EXPECT_TRUE(f.type == FixType::k3D || f.type == FixType::k2D);
    EXPECT_EQ(f.dgps_station, -1);
    EXPECT_FALSE(f.sigma_from_gst);  // no GST: sigma from HDOP x 5 m
    EXPECT_NEAR(f.sigma_n, f.hdop * 5.0 / std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(f.latitude_deg, -27.21, 0.01);
    EXPECT_NEAR(f.longitude_deg, 153.05, 0.01);
    vmax = std::max(vmax, f.speed_mps);
  }
  EXPECT_EQ(none, 5);
  EXPECT_EQ(autonomous, 68);
  EXPECT_NEAR(vmax, 9.60 / 3.6, 1e-3);  // top speed: RMC 5.19 kn, VTG 9.60 km/h
  EXPECT_EQ(p.counters().no_fix, 5);
}

std::string WithChecksum(const std::string& body) {
  unsigned c = 0;
  for (char ch : body) c ^= static_cast<unsigned char>(ch);
  char b[8];
  std::snprintf(b, sizeof b, "*%02X", c);
  return "$" + body + b;
}

TEST(Nmea, BrokenSentencesAreCountedNotFatal) {
  NmeaParser p;
  GnssFix f;
  bool have = false;
  const std::string good = WithChecksum("GPGGA,123519,4807.038,N,01131.000,E,4,08,0.9,545.4,M,46.9,M,1.2,0031");
  ASSERT_EQ(p.Feed(good, &f, &have), SentenceResult::kUsed);
  ASSERT_TRUE(have);
  EXPECT_EQ(f.type, FixType::kRtkFixed);
  EXPECT_NEAR(f.latitude_deg, 48 + 7.038 / 60, 1e-12);
  EXPECT_NEAR(f.longitude_deg, 11 + 31.0 / 60, 1e-12);
  EXPECT_EQ(f.dgps_station, 31);
  EXPECT_NEAR(f.dgps_age_s, 1.2, 1e-12);
  EXPECT_NEAR(f.sigma_n, 0.9 * 0.015 / std::sqrt(2.0), 1e-12);  // RTK fixed UERE
  std::string bad = good;
  bad[10] = '9';
  EXPECT_EQ(p.Feed(bad, &f, &have), SentenceResult::kBadChecksum);
  EXPECT_FALSE(have);
  EXPECT_EQ(p.Feed(good.substr(0, 30), &f, &have), SentenceResult::kNoChecksum);  // truncated
  EXPECT_EQ(p.Feed("garbage \x01\x02", &f, &have), SentenceResult::kNotNmea);
  EXPECT_EQ(p.Feed(WithChecksum("GPGGA,,,,,,0,00,,,M,,M,,"), &f, &have), SentenceResult::kUsed);  // no fix
  EXPECT_TRUE(have);
  EXPECT_EQ(f.type, FixType::kNone);
  EXPECT_EQ(p.Feed(WithChecksum("GPGGA,123520,,,,,1,05,1.0,,M,,M,,"), &f, &have), SentenceResult::kMalformed);
  EXPECT_EQ(p.Feed(WithChecksum("GPGGA,123520,4807.038,N,01131.000,E,9,05,1.0,1,M,,M,,"), &f, &have),
            SentenceResult::kMalformed);  // quality beyond 8
  EXPECT_EQ(p.Feed(WithChecksum("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W"), &f, &have),
            SentenceResult::kUsed);
  EXPECT_EQ(p.Feed(WithChecksum("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,991394,003.1,W"), &f, &have),
            SentenceResult::kMalformed);  // month 13
  EXPECT_EQ(p.Feed(WithChecksum("GPGST,123519,1,2,3"), &f, &have), SentenceResult::kMalformed);
  EXPECT_EQ(p.Feed(WithChecksum("GPGSV,3,1,11"), &f, &have), SentenceResult::kIgnored);
  // After RMC (1994-03-23) and a GST, the next GGA carries the date and the GST sigmas.
  ASSERT_EQ(p.Feed(WithChecksum("GNGST,123520,0.5,1,1,0,0.12,0.15,0.30"), &f, &have), SentenceResult::kUsed);
  ASSERT_EQ(p.Feed(WithChecksum("GNGGA,123520,4807.038,N,01131.000,E,5,08,0.9,545.4,M,46.9,M,,"), &f, &have),
            SentenceResult::kUsed);
  EXPECT_EQ(f.type, FixType::kRtkFloat);
  EXPECT_TRUE(f.sigma_from_gst);
  EXPECT_NEAR(f.sigma_e, 0.15, 1e-12);
  EXPECT_EQ(f.utc_us, (764380800LL + 12 * 3600 + 35 * 60 + 20) * 1000000LL);
  EXPECT_NEAR(f.speed_mps, 22.4 * 0.514444, 1e-9);
  const auto& c = p.counters();
  EXPECT_EQ(c.bad_checksum, 1);
  EXPECT_EQ(c.no_checksum, 1);
  EXPECT_EQ(c.not_nmea, 1);
  EXPECT_EQ(c.malformed, 4);
}

TEST(SiteFrame, RoundTripsAndAgreesWithTheGeodesicUpTo10km) {
  // Sites far from each other and from the equator; points up to 10 km away, at the origin's
  // ellipsoidal height h. The geodesic (length s) runs on the ellipsoid, the points at height h: the
  // arc there is s (1 + h/R), and its chord |p_W| is shorter than the arc by ~s^3/(24 R^2) = 1.0 mm
  // at 10 km. With R = 6371 km (the local radius differs by < 0.5%: < 0.8 mm at 100 m and 10 km),
  // both must agree to 3 mm; the round trip to 1 um.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const Geodetic origin : {Geodetic{52.52, 13.40, 34}, Geodetic{-33.86, 151.21, 5}, Geodetic{69.65, 18.96, 100}}) {
    const SiteFrame site(origin);
    for (int k = 0; k < 200; ++k) {
      const Vec3 p{10000 * u(rng), 10000 * u(rng), 0};
      if (std::hypot(p.x, p.y) > 10000) continue;
      const Geodetic g = site.Reverse(p);
      const Vec3 back = site.Forward(g);
      EXPECT_LT(Norm(back - p), 1e-6);
      Geodetic same_h = g;
      same_h.height_m = origin.height_m;
      const double s = GeodesicDistance(origin, same_h);
      const Vec3 q = site.Forward(same_h);
      EXPECT_NEAR(Norm(q), s * (1 + origin.height_m / 6371e3), 3e-3) << "s = " << s;
    }
  }
  // NED: north is +x, up is -z.
  const SiteFrame site({45, 7, 0});
  EXPECT_GT(site.Forward({45.001, 7, 0}).x, 100);
  EXPECT_LT(site.Forward({45, 7, 10}).z, -9.99);
  EXPECT_THROW(SiteFrame({95, 0, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace mocap::positioning
