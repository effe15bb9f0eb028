// LineReader: lines of any length read back exactly (each byte searched once, so a long line is
// linear, see mocap-bench-filter's LineReader rows), a line past max_line is an error naming its
// number, a UTF-8 byte-order mark is skipped, short and unterminated files read right.
#include "mocap/io/line_reader.h"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <fstream>
#include <string>
#include <vector>

namespace mocap::io {
namespace {

std::string WriteTemp(const std::string& text) {
  char tmpl[] = "/tmp/mocap_lines_XXXXXX";
  const int fd = mkstemp(tmpl);
  close(fd);
  std::ofstream(tmpl, std::ios::binary) << text;
  return tmpl;
}

std::vector<std::string> Lines(const std::string& text, size_t max_line = LineReader::kDefaultMaxLine) {
  LineReader r(WriteTemp(text), max_line);
  std::vector<std::string> out;
  for (std::string l; r.Next(&l);) out.push_back(l);
  return out;
}

TEST(LineReader, ShortFilesAndLineEnds) {
  EXPECT_EQ(Lines(""), std::vector<std::string>{});
  EXPECT_EQ(Lines("a\n"), std::vector<std::string>{"a"});
  EXPECT_EQ(Lines("a"), std::vector<std::string>{"a"});
  EXPECT_EQ(Lines("\n"), std::vector<std::string>{""});
  EXPECT_EQ(Lines("ab\r\ncd"), (std::vector<std::string>{"ab", "cd"}));
  EXPECT_EQ(Lines("x\n\ny\n"), (std::vector<std::string>{"x", "", "y"}));
}

TEST(LineReader, AByteOrderMarkIsSkipped) {
  EXPECT_EQ(Lines("\xEF\xBB\xBFt,gx\n1,2\n"), (std::vector<std::string>{"t,gx", "1,2"}));
  EXPECT_EQ(Lines("\xEF\xBB\xBF"), std::vector<std::string>{});
  EXPECT_EQ(Lines("\xEF\xBB\xBFq"), std::vector<std::string>{"q"});
  // Only at the start of the file.
  EXPECT_EQ(Lines("a\n\xEF\xBB\xBF" "b\n"), (std::vector<std::string>{"a", "\xEF\xBB\xBF" "b"}));
}

TEST(LineReader, LongLinesReadBackExactly) {
  std::string big(5u << 20, 'x');
  for (size_t i = 0; i < big.size(); i += 997) big[i] = static_cast<char>('a' + i % 26);
  const auto v = Lines("head\n" + big + "\ntail");
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0], "head");
  EXPECT_EQ(v[1], big);
  EXPECT_EQ(v[2], "tail");
}

TEST(LineReader, ALineBeyondTheLimitIsAnErrorNamingIt) {
  const std::string path = WriteTemp("one\ntwo\n" + std::string(3u << 20, 'z') + "\nfour\n");
  LineReader r(path, 1u << 20);
  std::string l;
  ASSERT_TRUE(r.Next(&l));
  ASSERT_TRUE(r.Next(&l));
  try {
    r.Next(&l);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":3: line longer than 1 MiB"), std::string::npos) << e.what();
  }
  // Unterminated at the end of the file too.
  LineReader u(WriteTemp(std::string(3u << 20, 'z')), 1u << 20);
  EXPECT_THROW(u.Next(&l), std::runtime_error);
}

}  // namespace
}  // namespace mocap::io
