# Run after lcm-gen (cmake -DFILE=header.hpp -P LcmHarden.cmake): makes the generated C++ decoder
# refuse the lengths that LCM 1.3.1's code trusts. A string length below 1 (lcm-gen assigns
# length - 1 bytes: 0 throws std::length_error, INT32_MIN overflows to 2^31 - 1 and reads 2 GB
# past the buffer: a segfault found by fuzz/fuzz_lcm_decode), and an array count below 0 or
# larger than the bytes left (a resize of gigabytes). The encoding is unchanged; only decode() of
# messages that no LCM publisher produces now returns -1.
cmake_policy(SET CMP0007 NEW)
file(READ "${FILE}" text)
string(REGEX MATCHALL "if\\(__[A-Za-z0-9_]+ > maxlen - pos\\) return -1;" strings "${text}")
string(REGEX REPLACE "if\\((__[A-Za-z0-9_]+) > maxlen - pos\\) return -1;"
       "if(\\1 < 1 || \\1 > maxlen - pos) return -1;" text "${text}")
string(REGEX REPLACE "this->([A-Za-z0-9_]+)\\.resize\\(this->([A-Za-z0-9_]+)\\);"
       "if(this->\\2 < 0 || this->\\2 > maxlen - pos) return -1;\n        this->\\1.resize(this->\\2);" text "${text}")
list(LENGTH strings n)
if(n EQUAL 0 AND text MATCHES "\\.assign\\(")
  message(FATAL_ERROR "LcmHarden: no string length check found in ${FILE}: has lcm-gen's output changed?")
endif()
file(WRITE "${FILE}" "${text}")
