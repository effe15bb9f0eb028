#pragma once
// NMEA 0183 (pure): sentence checksums and fields, and a receiver-state accumulator that turns a
// stream of GGA, RMC, GST, GSA and VTG sentences into position fixes.
//
// One fix per GGA (the epoch's position), carrying the newest GST error estimate (sigma of latitude,
// longitude and altitude, m) when the receiver sends GST, else sigmas derived from the dilution of
// precision: sigma_h = HDOP * UERE / sqrt(2) per horizontal axis, sigma_v = VDOP * UERE (VDOP from
// GSA, else 1.5 HDOP), UERE by fix type (autonomous 5 m, DGPS 0.7 m, RTK float 0.25 m, RTK fixed
// 0.015 m). The date comes from RMC (a GGA-only stream has none: utc_us is then -1).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace mocap::positioning {

enum class SentenceResult {
  kUsed,          // parsed and applied
  kIgnored,       // valid, but a sentence type we do not use (GSV, GLL, ZDA, proprietary)
  kNotNmea,       // does not start with '$' or '!' (comment, garbage)
  kNoChecksum,    // no "*hh" (checksums are required)
  kBadChecksum,   // checksum mismatch
  kMalformed,     // a used sentence with missing or unparsable fields
};
const char* SentenceResultName(SentenceResult r);

/// Fix types (root_fix_t.FIX_* values).
enum class FixType : int8_t { kNone = 0, k2D = 1, k3D = 2, kDgps = 3, kRtkFloat = 4, kRtkFixed = 5, kEstimated = 7, kSimulated = 8 };
const char* FixTypeName(FixType t);

struct GnssFix {
  int64_t utc_us = -1;        // time of validity, us since the epoch (-1 when no date was seen yet)
  double time_of_day_s = 0;   // UTC seconds of the day from GGA
  FixType type = FixType::kNone;
  int gga_quality = 0;        // 0..8 as sent
  double latitude_deg = 0, longitude_deg = 0;  // WGS84
  double altitude_msl_m = 0;  // above mean sea level
  double geoid_separation_m = 0;
  double height_m = 0;        // above the ellipsoid = MSL + geoid separation
  int satellites = -1;
  double hdop = -1, vdop = -1, pdop = -1;
  double sigma_n = -1, sigma_e = -1, sigma_d = -1;  // 1-sigma, m
  bool sigma_from_gst = false;
  double dgps_age_s = -1;     // -1 when not given
  int dgps_station = -1;
  double speed_mps = -1, course_deg = -1;  // from RMC/VTG, -1 when unknown
};

/// Checks "$...*hh" framing and checksum; on success *body is the text between '$' and '*'.
SentenceResult CheckSentence(std::string_view line, std::string_view* body);

class NmeaParser {
 public:
  /// One line (CR/LF ignored). When it completes a fix (a GGA), *fix is filled and *have_fix set.
  SentenceResult Feed(std::string_view line, GnssFix* fix, bool* have_fix);

  struct Counters {
    int64_t used = 0, ignored = 0, not_nmea = 0, no_checksum = 0, bad_checksum = 0, malformed = 0, fixes = 0,
            no_fix = 0;
  };
  const Counters& counters() const { return counters_; }

 private:
  SentenceResult Gga(const std::vector<std::string_view>& f, GnssFix* fix, bool* have_fix);
  SentenceResult Rmc(const std::vector<std::string_view>& f);
  SentenceResult Gst(const std::vector<std::string_view>& f);
  SentenceResult Gsa(const std::vector<std::string_view>& f);
  SentenceResult Vtg(const std::vector<std::string_view>& f);

  Counters counters_;
  int64_t date_us_ = -1;  // UTC midnight of the RMC date
  double gst_sn_ = -1, gst_se_ = -1, gst_sd_ = -1, gst_time_ = -1;
  double vdop_ = -1, pdop_ = -1;
  int gsa_mode_ = 0;
  double speed_ = -1, course_ = -1;
};

}  // namespace mocap::positioning
