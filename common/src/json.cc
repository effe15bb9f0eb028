#include "mocap/common/json.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace mocap {

std::string Json::Quote(std::string_view s) {
  std::string o = "\"";
  for (char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\r': o += "\\r"; break;
      case '\t': o += "\\t"; break;
      default:
        if (c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += ch;
        }
    }
  }
  return o + "\"";
}

void Json::BeforeValue() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (stack_.empty()) {
    if (!out_.empty()) throw std::logic_error("Json: a second top-level value");
    return;
  }
  if (stack_.back().object) throw std::logic_error("Json: a value in an object needs a Key first");
  out_ += stack_.back().count++ ? ",\n" : "\n";
  out_.append(2 * stack_.size(), ' ');
}

Json& Json::Key(std::string_view k) {
  if (stack_.empty() || !stack_.back().object || after_key_) throw std::logic_error("Json: Key outside an object");
  out_ += stack_.back().count++ ? ",\n" : "\n";
  out_.append(2 * stack_.size(), ' ');
  out_ += Quote(k) + ": ";
  after_key_ = true;
  return *this;
}

Json& Json::BeginObject() {
  BeforeValue();
  out_ += "{";
  stack_.push_back({true, 0});
  return *this;
}
Json& Json::BeginArray() {
  BeforeValue();
  out_ += "[";
  stack_.push_back({false, 0});
  return *this;
}
Json& Json::EndObject() {
  if (stack_.empty() || !stack_.back().object || after_key_) throw std::logic_error("Json: EndObject");
  const bool any = stack_.back().count > 0;
  stack_.pop_back();
  if (any) {
    out_ += "\n";
    out_.append(2 * stack_.size(), ' ');
  }
  out_ += "}";
  return *this;
}
Json& Json::EndArray() {
  if (stack_.empty() || stack_.back().object) throw std::logic_error("Json: EndArray");
  const bool any = stack_.back().count > 0;
  stack_.pop_back();
  if (any) {
    out_ += "\n";
    out_.append(2 * stack_.size(), ' ');
  }
  out_ += "]";
  return *this;
}
Json& Json::String(std::string_view s) {
  BeforeValue();
  out_ += Quote(s);
  return *this;
}
Json& Json::Number(double v, int digits) {
  if (!std::isfinite(v)) return Null();
  BeforeValue();
  char b[64];
  if (digits >= 0) std::snprintf(b, sizeof b, "%.*f", digits, v);
  else std::snprintf(b, sizeof b, "%.17g", v);
  out_ += b;
  return *this;
}
Json& Json::Integer(int64_t v) {
  BeforeValue();
  out_ += std::to_string(v);
  return *this;
}
Json& Json::Bool(bool b) {
  BeforeValue();
  out_ += b ? "true" : "false";
  return *this;
}
Json& Json::Null() {
  BeforeValue();
  out_ += "null";
  return *this;
}
std::string Json::str() const { return stack_.empty() && !out_.empty() ? out_ + "\n" : out_; }

}  // namespace mocap
