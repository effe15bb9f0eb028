#pragma once
// A small command-line parser shared by every executable (pure: it only reads argv).
// Supports --name VALUE, --name=VALUE, -x VALUE, boolean --flag, and "--" to end options.
// Unknown flags and missing or malformed values are errors that name the flag.
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mocap {

class FlagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class FlagParser {
 public:
  FlagParser(std::string program, std::string summary);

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

  /// Parses argv; returns the positional arguments. Throws FlagError.
  std::vector<std::string> Parse(int argc, const char* const* argv) const;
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
  std::string program_, summary_, epilog_, usage_;
  std::vector<Flag> flags_;
};

/// Parses a double, whole string; throws FlagError naming `what`.
double ParseDoubleOrThrow(const std::string& s, const std::string& what);
long ParseIntOrThrow(const std::string& s, const std::string& what);

}  // namespace mocap
