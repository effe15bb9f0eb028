#include <gtest/gtest.h>

#include <cmath>

#include "mocap/common/csv.h"
#include "mocap/common/flags.h"

namespace mocap {
namespace {

TEST(Csv, ParsesNumbersNanAndRejectsGarbageNamingTheField) {
  double v[4];
  std::string err;
  ASSERT_TRUE(csv::ParseNumbers("1.5,-2e-3, nan,+4\r", 4, v, &err)) << err;
  EXPECT_EQ(v[0], 1.5);
  EXPECT_EQ(v[1], -2e-3);
  EXPECT_TRUE(std::isnan(v[2]));
  EXPECT_EQ(v[3], 4);
  EXPECT_FALSE(csv::ParseNumbers("1,2,x3,4", 4, v, &err));
  EXPECT_NE(err.find("field 3"), std::string::npos) << err;
  EXPECT_FALSE(csv::ParseNumbers("1,2,3", 4, v, &err));
  EXPECT_NE(err.find("expected 4 fields, got 3"), std::string::npos) << err;
  EXPECT_FALSE(csv::ParseNumbers("1,2,3,4,5", 4, v, &err));
  EXPECT_FALSE(csv::ParseNumbers("1,,3,4", 4, v, &err));
  EXPECT_FALSE(csv::ParseNumbers("1,2,3,4.0.1", 4, v, &err));
}

TEST(Csv, HeaderIndexFindsColumnsByName) {
  const auto idx = csv::HeaderIndex("t, gx,gy,extra,gz", {"t", "gx", "gz", "missing"});
  EXPECT_EQ(idx, (std::vector<int>{0, 1, 4, -1}));
  EXPECT_EQ(csv::FormatDouble(0.1), "0.1");
  EXPECT_EQ(csv::FormatDouble(NAN), "nan");
}

TEST(Flags, ParsesAllFormsAndNamesBadFlags) {
  std::string s = "def";
  double d = 1;
  int n = 0;
  bool b = false;
  FlagParser p("prog", "summary");
  p.AddString("name", 'n', &s, "X", "a string");
  p.AddDouble("gain", 0, &d, "a double");
  p.AddInt("count", 'c', &n, "an int");
  p.AddBool("flag", 'f', &b, "a bool");
  const char* argv[] = {"prog", "--name=abc", "--gain", "2.5", "-c", "7", "-f", "pos", "--", "-x"};
  const auto pos = p.Parse(10, argv);
  EXPECT_EQ(s, "abc");
  EXPECT_EQ(d, 2.5);
  EXPECT_EQ(n, 7);
  EXPECT_TRUE(b);
  EXPECT_EQ(pos, (std::vector<std::string>{"pos", "-x"}));
  const char* bad1[] = {"prog", "--nope"};
  EXPECT_THROW(p.Parse(2, bad1), FlagError);
  const char* bad2[] = {"prog", "--gain", "fast"};
  try {
    p.Parse(3, bad2);
    FAIL();
  } catch (const FlagError& e) {
    EXPECT_NE(std::string(e.what()).find("--gain"), std::string::npos);
  }
  const char* bad3[] = {"prog", "--count"};
  EXPECT_THROW(p.Parse(2, bad3), FlagError);
  EXPECT_NE(p.Help().find("--gain X"), std::string::npos);
}

}  // namespace
}  // namespace mocap
