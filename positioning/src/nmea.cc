#include "mocap/positioning/nmea.h"
#include "mocap/common/number.h"

#include <charconv>
#include <cmath>

#include "mocap/common/csv.h"

namespace mocap::positioning {
namespace {

bool Num(std::string_view f, double* v) { return ParseNumber(f, v); }
bool Int(std::string_view f, int* v) { return ParseInteger(f, v); }
int Hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}
// ddmm.mmmm + hemisphere -> signed degrees.
bool Coordinate(std::string_view v, std::string_view hemi, int deg_digits, double* out) {
  if (v.size() < static_cast<size_t>(deg_digits) + 2) return false;
  double deg = 0, min = 0;
  if (!Num(v.substr(0, deg_digits), &deg) || !Num(v.substr(deg_digits), &min) || min < 0 || min >= 60 || deg < 0)
    return false;
  double d = deg + min / 60.0;
  if (d > (deg_digits == 2 ? 90.0 : 180.0)) return false;  // off the globe (found by fuzz_nmea)
  if (hemi == "S" || hemi == "W") d = -d;
  else if (hemi != "N" && hemi != "E") return false;
  *out = d;
  return true;
}
bool TimeOfDay(std::string_view v, double* s) {
  double t = 0;
  if (v.size() < 6 || !Num(v, &t) || !(t >= 0 && t < 240000)) return false;  // (9e120 was cast: fuzz_nmea)
  const int hh = static_cast<int>(t / 10000), mm = static_cast<int>(t / 100) % 100;
  const double ss = t - hh * 10000 - mm * 100;
  if (hh > 23 || mm > 59 || ss >= 61) return false;
  *s = hh * 3600 + mm * 60 + ss;
  return true;
}
// Days since 1970-01-01 of a civil date (Howard Hinnant's algorithm).
int64_t DaysFromCivil(int y, unsigned m, unsigned d) {
  y -= m <= 2;
  const int era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return static_cast<int64_t>(era) * 146097 + static_cast<int64_t>(doe) - 719468;
}
double Uere(FixType t) {
  switch (t) {
    case FixType::kDgps: return 0.7;
    case FixType::kRtkFloat: return 0.25;
    case FixType::kRtkFixed: return 0.015;
    default: return 5.0;
  }
}

}  // namespace

const char* SentenceResultName(SentenceResult r) {
  switch (r) {
    case SentenceResult::kUsed: return "used";
    case SentenceResult::kIgnored: return "ignored";
    case SentenceResult::kNotNmea: return "not NMEA";
    case SentenceResult::kNoChecksum: return "no checksum";
    case SentenceResult::kBadChecksum: return "bad checksum";
    case SentenceResult::kMalformed: return "malformed";
  }
  return "?";
}

const char* FixTypeName(FixType t) {
  switch (t) {
    case FixType::kNone: return "none";
    case FixType::k2D: return "2D";
    case FixType::k3D: return "3D";
    case FixType::kDgps: return "DGPS";
    case FixType::kRtkFloat: return "RTK float";
    case FixType::kRtkFixed: return "RTK fixed";
    case FixType::kEstimated: return "estimated";
    case FixType::kSimulated: return "simulated";
  }
  return "?";
}

SentenceResult CheckSentence(std::string_view line, std::string_view* body) {
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n' || line.back() == ' ')) line.remove_suffix(1);
  if (line.empty() || (line[0] != '$' && line[0] != '!')) return SentenceResult::kNotNmea;
  const size_t star = line.rfind('*');
  if (star == std::string_view::npos || star + 3 != line.size()) return SentenceResult::kNoChecksum;
  const int h = Hex(line[star + 1]), l = Hex(line[star + 2]);
  if (h < 0 || l < 0) return SentenceResult::kNoChecksum;
  unsigned cs = 0;
  for (size_t i = 1; i < star; ++i) cs ^= static_cast<unsigned char>(line[i]);
  if (cs != static_cast<unsigned>(h * 16 + l)) return SentenceResult::kBadChecksum;
  *body = line.substr(1, star - 1);
  return SentenceResult::kUsed;
}

SentenceResult NmeaParser::Feed(std::string_view line, GnssFix* fix, bool* have_fix) {
  *have_fix = false;
  std::string_view body;
  SentenceResult r = CheckSentence(line, &body);
  if (r == SentenceResult::kUsed) {
    const auto f = csv::Split(body);
    const std::string_view type = f[0].size() >= 5 ? f[0].substr(f[0].size() - 3) : std::string_view();
    if (f[0].size() < 5 || f[0][0] == 'P') r = SentenceResult::kIgnored;  // proprietary ($PSTI, ...)
    else if (type == "GGA") r = Gga(f, fix, have_fix);
    else if (type == "RMC") r = Rmc(f);
    else if (type == "GST") r = Gst(f);
    else if (type == "GSA") r = Gsa(f);
    else if (type == "VTG") r = Vtg(f);
    else r = SentenceResult::kIgnored;
  }
  switch (r) {
    case SentenceResult::kUsed: ++counters_.used; break;
    case SentenceResult::kIgnored: ++counters_.ignored; break;
    case SentenceResult::kNotNmea: ++counters_.not_nmea; break;
    case SentenceResult::kNoChecksum: ++counters_.no_checksum; break;
    case SentenceResult::kBadChecksum: ++counters_.bad_checksum; break;
    case SentenceResult::kMalformed: ++counters_.malformed; break;
  }
  return r;
}

SentenceResult NmeaParser::Gga(const std::vector<std::string_view>& f, GnssFix* out, bool* have_fix) {
  // $--GGA,time,lat,N,lon,E,quality,sats,hdop,alt,M,geoid,M,dgps_age,station
  if (f.size() < 15) return SentenceResult::kMalformed;
  GnssFix x;
  if (!Int(f[6], &x.gga_quality) || x.gga_quality < 0 || x.gga_quality > 8) return SentenceResult::kMalformed;
  const bool have_time = TimeOfDay(f[1], &x.time_of_day_s);
  if (!have_time && x.gga_quality != 0) return SentenceResult::kMalformed;
  if (x.gga_quality == 0) {  // a receiver without a fix (time may be empty too): reported as such
    ++counters_.no_fix;
    x.type = FixType::kNone;
    x.utc_us = date_us_ >= 0 && have_time ? date_us_ + static_cast<int64_t>(std::llround(x.time_of_day_s * 1e6)) : -1;
    *out = x;
    *have_fix = true;
    return SentenceResult::kUsed;
  }
  if (!Coordinate(f[2], f[3], 2, &x.latitude_deg) || !Coordinate(f[4], f[5], 3, &x.longitude_deg) ||
      !Num(f[9], &x.altitude_msl_m) || std::fabs(x.altitude_msl_m) > 1e5)
    return SentenceResult::kMalformed;
  if (!Num(f[11], &x.geoid_separation_m) || std::fabs(x.geoid_separation_m) > 1000) x.geoid_separation_m = 0;
  x.height_m = x.altitude_msl_m + x.geoid_separation_m;
  if (!Int(f[7], &x.satellites)) x.satellites = -1;
  if (!Num(f[8], &x.hdop)) x.hdop = -1;
  if (!Num(f[13], &x.dgps_age_s)) x.dgps_age_s = -1;
  if (!Int(f[14], &x.dgps_station)) x.dgps_station = -1;
  switch (x.gga_quality) {
    case 1: x.type = gsa_mode_ == 2 ? FixType::k2D : FixType::k3D; break;
    case 2: x.type = FixType::kDgps; break;
    case 3: x.type = FixType::k3D; break;  // PPS: precise time, not a differential position
    case 4: x.type = FixType::kRtkFixed; break;
    case 5: x.type = FixType::kRtkFloat; break;
    case 6:
    case 7: x.type = FixType::kEstimated; break;
    case 8: x.type = FixType::kSimulated; break;
  }
  if (x.type != FixType::kDgps && x.type != FixType::kRtkFixed && x.type != FixType::kRtkFloat) x.dgps_station = -1;
  if (gst_sn_ > 0) {
    x.sigma_n = gst_sn_, x.sigma_e = gst_se_, x.sigma_d = gst_sd_;
    x.sigma_from_gst = true;
  } else if (x.hdop > 0) {
    const double u = Uere(x.type);
    x.sigma_n = x.sigma_e = x.hdop * u / std::sqrt(2.0);
    x.sigma_d = (vdop_ > 0 ? vdop_ : 1.5 * x.hdop) * u;
  }
  x.vdop = vdop_;
  x.pdop = pdop_;
  x.speed_mps = speed_;
  x.course_deg = course_;
  x.utc_us = date_us_ >= 0 ? date_us_ + static_cast<int64_t>(std::llround(x.time_of_day_s * 1e6)) : -1;
  ++counters_.fixes;
  *out = x;
  *have_fix = true;
  return SentenceResult::kUsed;
}

SentenceResult NmeaParser::Rmc(const std::vector<std::string_view>& f) {
  // $--RMC,time,status,lat,N,lon,E,speed_kn,course,ddmmyy,magvar,E[,mode]
  if (f.size() < 10) return SentenceResult::kMalformed;
  if (f[9].size() == 6) {
    int d = 0, m = 0, y = 0;
    if (!Int(f[9].substr(0, 2), &d) || !Int(f[9].substr(2, 2), &m) || !Int(f[9].substr(4, 2), &y) || m < 1 || m > 12 ||
        d < 1 || d > 31)
      return SentenceResult::kMalformed;
    // Two-digit year: 80..99 -> 19yy, 00..79 -> 20yy (NMEA predates 2000; GPS began in 1980).
    const int year = y >= 80 ? 1900 + y : 2000 + y;
    date_us_ = DaysFromCivil(year, static_cast<unsigned>(m), static_cast<unsigned>(d)) * 86400LL * 1000000LL;
  }
  double kn = 0, c = 0;
  if (f[2] == "A" && Num(f[7], &kn)) speed_ = kn * 0.514444;
  if (f[2] == "A" && Num(f[8], &c)) course_ = c;
  return SentenceResult::kUsed;
}

SentenceResult NmeaParser::Gst(const std::vector<std::string_view>& f) {
  // $--GST,time,rms,semi_major,semi_minor,orientation,sigma_lat,sigma_lon,sigma_alt
  if (f.size() < 9) return SentenceResult::kMalformed;
  double t = 0, a = 0, b = 0, c = 0;
  if (!TimeOfDay(f[1], &t) || !Num(f[6], &a) || !Num(f[7], &b) || !Num(f[8], &c) || a < 0 || b < 0 || c < 0)
    return SentenceResult::kMalformed;
  gst_time_ = t;
  gst_sn_ = a, gst_se_ = b, gst_sd_ = c;
  return SentenceResult::kUsed;
}

SentenceResult NmeaParser::Gsa(const std::vector<std::string_view>& f) {
  // $--GSA,mode,fix(1/2/3),sv x12,pdop,hdop,vdop
  if (f.size() < 18) return SentenceResult::kMalformed;
  int mode = 0;
  if (!Int(f[2], &mode)) return SentenceResult::kMalformed;
  gsa_mode_ = mode;
  double p = 0, v = 0;
  if (Num(f[15], &p)) pdop_ = p;
  if (Num(f[17], &v)) vdop_ = v;
  return SentenceResult::kUsed;
}

SentenceResult NmeaParser::Vtg(const std::vector<std::string_view>& f) {
  // $--VTG,course_T,T,course_M,M,speed_kn,N,speed_kmh,K[,mode]
  if (f.size() < 9) return SentenceResult::kMalformed;
  double kmh = 0, c = 0;
  if (Num(f[7], &kmh)) speed_ = kmh / 3.6;
  if (Num(f[1], &c)) course_ = c;
  return SentenceResult::kUsed;
}

}  // namespace mocap::positioning
