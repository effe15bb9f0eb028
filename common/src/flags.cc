#include "mocap/common/flags.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "mocap/common/csv.h"
#include "mocap/common/number.h"

namespace mocap {

double ParseDoubleOrThrow(const std::string& s, const std::string& what) { return NumberOrThrow<FlagError>(s, what); }

long ParseIntOrThrow(const std::string& s, const std::string& what) {
  return IntegerOrThrow<long, FlagError>(s, what);
}

const char* Version() { return MOCAP_VERSION; }

FlagParser::FlagParser(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {
  Add({"help", 'h', "", "show this help and exit", "", [this](const std::string&) { help_ = true; }});
  Add({"version", 'V', "", "show the version and exit", "", [this](const std::string&) { version_ = true; }});
}

void FlagParser::Add(Flag f) {
  for (const auto& g : flags_)
    if (g.long_name == f.long_name || (f.short_name != 0 && g.short_name == f.short_name))
      throw std::logic_error(program_ + ": flag --" + f.long_name + " defined twice");
  flags_.push_back(std::move(f));
}

std::vector<std::string> FlagParser::ParseOrExit(int argc, const char* const* argv) {
  std::vector<std::string> pos;
  try {
    pos = Parse(argc, argv);
  } catch (const FlagError& e) {
    std::cerr << program_ << ": " << e.what() << "\n";
    std::exit(exit_code::kUsage);
  }
  if (help_) {
    std::cout << Help();
    std::exit(exit_code::kOk);
  }
  if (version_) {
    std::cout << program_ << " " << Version() << "\n";
    std::exit(exit_code::kOk);
  }
  return pos;
}

void FlagParser::AddString(const std::string& l, char s, std::string* t, const std::string& vn,
                           const std::string& h) {
  Add({l, s, vn, h, *t, [t](const std::string& v) { *t = v; }});
}
void FlagParser::AddDouble(const std::string& l, char s, double* t, const std::string& h) {
  Add({l, s, "X", h, csv::FormatDouble(*t),
                    [t, l](const std::string& v) { *t = ParseDoubleOrThrow(v, "--" + l); }});
}
void FlagParser::AddInt(const std::string& l, char s, int* t, const std::string& h) {
  Add({l, s, "N", h, std::to_string(*t),
                    [t, l](const std::string& v) { *t = IntegerOrThrow<int, FlagError>(v, "--" + l); }});
}
void FlagParser::AddBool(const std::string& l, char s, bool* t, const std::string& h) {
  Add({l, s, "", h, "", [t](const std::string&) { *t = true; }});
}
void FlagParser::AddCustom(const std::string& l, char s, const std::string& vn, const std::string& h,
                           std::function<void(const std::string&)> set) {
  Add({l, s, vn, h, "", std::move(set)});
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

std::vector<std::string> FlagParser::Parse(int argc, const char* const* argv) {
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
  // The program's own flags, then --help and --version (registered first).
  for (size_t k = 0; k < flags_.size(); ++k) {
    const Flag& f = flags_[(k + 2) % flags_.size()];
    std::string left = "  ";
    left += f.short_name ? std::string("-") + f.short_name + ", " : "    ";
    left += "--" + f.long_name;
    if (!f.value_name.empty()) left += " " + f.value_name;
    o << left;
    if (left.size() < 30) o << std::string(30 - left.size(), ' ');
    else o << "\n" << std::string(30, ' ');
    // A help text of several lines: each continuation line under the first.
    for (char ch : f.help) {
      o << ch;
      if (ch == '\n') o << std::string(30, ' ');
    }
    if (!f.value_name.empty() && !f.default_text.empty() && f.help.find("default") == std::string::npos)
      o << " [default: " << f.default_text << "]";
    o << "\n";
  }
  if (!exits_.empty()) {
    o << "\nExit codes:\n";
    for (const auto& [code, meaning] : exits_) o << "  " << code << "  " << meaning << "\n";
  }
  if (!epilog_.empty()) o << "\n" << epilog_ << "\n";
  return o.str();
}

}  // namespace mocap
