#pragma once
// A small command-line parser shared by every executable (pure: it only reads argv).
// Supports --name VALUE, --name=VALUE, -x VALUE, boolean --flag, and "--" to end options.
// Unknown flags and missing or malformed values are errors that name the flag. Every program
// gets -h/--help and -V/--version from it, and says its exit codes with AddExit (printed in
// --help under "Exit codes:"); the codes mean the same in every program (exit_code below).
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "mocap/common/number.h"

namespace mocap {

class FlagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The exit codes of every mocap executable.
namespace exit_code {
inline constexpr int kOk = 0;
inline constexpr int kFailure = 1;       // a runtime error: I/O, no data, a child failed
inline constexpr int kUsage = 2;         // bad flags, configuration or calibration
inline constexpr int kDamagedInput = 3;  // the input was damaged (what could be read was used)
}  // namespace exit_code

/// The project's version ("0.1.0"), as printed by --version.
const char* Version();

class FlagParser {
 public:
  /// Registers -h/--help and -V/--version.
  FlagParser(std::string program, std::string summary);
  FlagParser(const FlagParser&) = delete;
  FlagParser& operator=(const FlagParser&) = delete;

  void AddString(const std::string& long_name, char short_name, std::string* target,
                 const std::string& value_name, const std::string& help);
  void AddDouble(const std::string& long_name, char short_name, double* target, const std::string& help);
  void AddInt(const std::string& long_name, char short_name, int* target, const std::string& help);
  void AddBool(const std::string& long_name, char short_name, bool* target, const std::string& help);
  /// A flag with a custom setter (throws FlagError on a bad value).
  void AddCustom(const std::string& long_name, char short_name, const std::string& value_name,
                 const std::string& help, std::function<void(const std::string&)> set);
  /// The usage line after "Usage: " (default "<program> [options]").
  void SetUsage(std::string text) { usage_ = std::move(text); }
  /// A flag whose value is KEY=VALUE (value_name says what, e.g. "KEY=VALUE", "ID=FILE"): `set`
  /// gets the two halves; no '=' or an empty key is a FlagError naming the flag.
  void AddKeyValue(const std::string& long_name, char short_name, const std::string& value_name,
                   const std::string& help, std::function<void(const std::string& key, const std::string& value)> set);
  /// Extra text printed after the options in --help.
  void SetEpilog(std::string text) { epilog_ = std::move(text); }

  /// One line of the "Exit codes:" section of --help (use the exit_code constants).
  void AddExit(int code, std::string meaning) { exits_.emplace_back(code, std::move(meaning)); }

  /// Parses argv; returns the positional arguments. Throws FlagError. Sets help_requested() /
  /// version_requested() instead of printing.
  std::vector<std::string> Parse(int argc, const char* const* argv);
  /// Parse, then: --help prints Help() and exits 0, --version prints "<program> <version>" and
  /// exits 0, a FlagError prints "<program>: <error>" and exits 2.
  std::vector<std::string> ParseOrExit(int argc, const char* const* argv);
  bool help_requested() const { return help_; }
  bool version_requested() const { return version_; }
  const std::string& program() const { return program_; }
  std::string Help() const;

 private:
  struct Flag {
    std::string long_name;
    char short_name;
    std::string value_name;  // empty = boolean
    std::string help;
    std::string default_text;
    std::function<void(const std::string&)> set;
  };
  const Flag* Find(const std::string& long_name, char short_name) const;
  void Add(Flag f);
  std::string program_, summary_, epilog_, usage_;
  std::vector<Flag> flags_;
  std::vector<std::pair<int, std::string>> exits_;
  bool help_ = false, version_ = false;
};

/// Parses a double, whole string; throws FlagError naming `what`.
double ParseDoubleOrThrow(const std::string& s, const std::string& what);
long ParseIntOrThrow(const std::string& s, const std::string& what);

}  // namespace mocap
