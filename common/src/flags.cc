#include "mocap/common/flags.h"

#include <charconv>
#include <cmath>
#include <sstream>

#include "mocap/common/csv.h"

namespace mocap {

double ParseDoubleOrThrow(const std::string& s, const std::string& what) {
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
    throw FlagError(what + ": '" + s + "' is not a number");
  return v;
}

long ParseIntOrThrow(const std::string& s, const std::string& what) {
  long v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
    throw FlagError(what + ": '" + s + "' is not an integer");
  return v;
}

FlagParser::FlagParser(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {}

void FlagParser::AddString(const std::string& l, char s, std::string* t, const std::string& vn,
                           const std::string& h) {
  flags_.push_back({l, s, vn, h, *t, [t](const std::string& v) { *t = v; }});
}
void FlagParser::AddDouble(const std::string& l, char s, double* t, const std::string& h) {
  flags_.push_back({l, s, "X", h, csv::FormatDouble(*t),
                    [t, l](const std::string& v) { *t = ParseDoubleOrThrow(v, "--" + l); }});
}
void FlagParser::AddInt(const std::string& l, char s, int* t, const std::string& h) {
  flags_.push_back({l, s, "N", h, std::to_string(*t),
                    [t, l](const std::string& v) { *t = static_cast<int>(ParseIntOrThrow(v, "--" + l)); }});
}
void FlagParser::AddBool(const std::string& l, char s, bool* t, const std::string& h) {
  flags_.push_back({l, s, "", h, "", [t](const std::string&) { *t = true; }});
}
void FlagParser::AddCustom(const std::string& l, char s, const std::string& vn, const std::string& h,
                           std::function<void(const std::string&)> set) {
  flags_.push_back({l, s, vn, h, "", std::move(set)});
}

void FlagParser::AddKeyValue(const std::string& l, char s, const std::string& vn, const std::string& h,
                             std::function<void(const std::string&, const std::string&)> set) {
  AddCustom(l, s, vn, h, [l, vn, set = std::move(set)](const std::string& kv) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw FlagError("--" + l + " wants " + vn + ", got '" + kv + "'");
    set(kv.substr(0, eq), kv.substr(eq + 1));
  });
}

const FlagParser::Flag* FlagParser::Find(const std::string& l, char s) const {
  for (const auto& f : flags_)
    if ((!l.empty() && f.long_name == l) || (s != 0 && f.short_name == s)) return &f;
  return nullptr;
}

std::vector<std::string> FlagParser::Parse(int argc, const char* const* argv) const {
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") {
      for (++i; i < argc; ++i) positional.emplace_back(argv[i]);
      break;
    }
    if (a.size() < 2 || a[0] != '-' || a == "-") {
      positional.push_back(a);
      continue;
    }
    std::string name, value;
    bool has_value = false;
    const Flag* f = nullptr;
    if (a[1] == '-') {
      name = a.substr(2);
      const size_t eq = name.find('=');
      if (eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        has_value = true;
      }
      f = Find(name, 0);
      name = "--" + name;
    } else {
      if (a.size() != 2) throw FlagError("unknown flag " + a + " (short flags take no attached value)");
      f = Find("", a[1]);
      name = a;
    }
    if (!f) throw FlagError("unknown flag " + name + " (see --help)");
    if (f->value_name.empty()) {
      if (has_value) throw FlagError(name + " takes no value");
      f->set("");
      continue;
    }
    if (!has_value) {
      if (i + 1 >= argc) throw FlagError(name + " needs a value (" + f->value_name + ")");
      value = argv[++i];
    }
    f->set(value);
  }
  return positional;
}

std::string FlagParser::Help() const {
  std::ostringstream o;
  o << "Usage: " << (usage_.empty() ? program_ + " [options]" : usage_) << "\n" << summary_ << "\n\nOptions:\n";
  for (const auto& f : flags_) {
    std::string left = "  ";
    left += f.short_name ? std::string("-") + f.short_name + ", " : "    ";
    left += "--" + f.long_name;
    if (!f.value_name.empty()) left += " " + f.value_name;
    o << left;
    if (left.size() < 30) o << std::string(30 - left.size(), ' ');
    else o << "\n" << std::string(30, ' ');
    o << f.help;
    if (!f.value_name.empty() && !f.default_text.empty()) o << " [default: " << f.default_text << "]";
    o << "\n";
  }
  if (!epilog_.empty()) o << "\n" << epilog_ << "\n";
  return o.str();
}

}  // namespace mocap
