#pragma once
// The one JSON writer (pure: builds text). Every tool's summary/score/bench JSON goes through it:
// strings are escaped, non-finite numbers are written as null (JSON has no NaN), and the output
// is indented two spaces per level.
//
//   Json j;
//   j.BeginObject();
//   j.Key("log").String(path);
//   j.Key("rms_deg").Number(1.25, 3);
//   j.Key("devices").BeginArray(); ... j.EndArray();
//   j.EndObject();
//   std::string text = j.str();
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace mocap {

class Json {
 public:
  Json& BeginObject();
  Json& EndObject();
  Json& BeginArray();
  Json& EndArray();
  /// The next member's name (inside an object only).
  Json& Key(std::string_view k);
  Json& String(std::string_view s);
  /// `digits` after the decimal point (fixed), or -1: 17 significant digits (reads back exactly).
  Json& Number(double v, int digits = -1);
  Json& Integer(int64_t v);
  Json& Bool(bool b);
  Json& Null();
  /// The text; a complete document ends with a newline.
  std::string str() const;

  /// s as a JSON string literal (with the quotes).
  static std::string Quote(std::string_view s);

 private:
  void BeforeValue();
  std::string out_;
  struct Level {
    bool object;
    int count;
  };
  std::vector<Level> stack_;
  bool after_key_ = false;
};

}  // namespace mocap
