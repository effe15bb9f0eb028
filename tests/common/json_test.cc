// The one JSON writer: escaping, non-finite numbers as null, nesting and layout, misuse refused.
#include "mocap/common/json.h"

#include <gtest/gtest.h>

#include <cmath>

namespace mocap {
namespace {

TEST(Json, WritesEscapedNestedDocuments) {
  Json j;
  j.BeginObject().Key("path").String("a \"b\"\\c\n\t\x01").Key("n").Number(1.25, 3).Key("i").Integer(-7);
  j.Key("nan").Number(NAN, 2).Key("inf").Number(INFINITY).Key("ok").Bool(true).Key("none").Null();
  j.Key("list").BeginArray().Integer(1).String("x").BeginObject().EndObject().BeginArray().EndArray().EndArray();
  j.EndObject();
  EXPECT_EQ(j.str(),
            "{\n  \"path\": \"a \\\"b\\\"\\\\c\\n\\t\\u0001\",\n  \"n\": 1.250,\n  \"i\": -7,\n  \"nan\": null,\n"
            "  \"inf\": null,\n  \"ok\": true,\n  \"none\": null,\n  \"list\": [\n    1,\n    \"x\",\n    {},\n    []\n  ]\n}\n");
  Json exact;
  exact.Number(0.1);
  EXPECT_EQ(exact.str(), "0.10000000000000001\n");  // 17 significant digits: reads back exactly
}

TEST(Json, RefusesWhatIsNotJson) {
  Json a;
  a.BeginObject();
  EXPECT_THROW(a.Integer(1), std::logic_error);  // a value without a key
  Json b;
  b.BeginArray();
  EXPECT_THROW(b.Key("k"), std::logic_error);
  EXPECT_THROW(b.EndObject(), std::logic_error);
  Json c;
  c.Integer(1);
  EXPECT_THROW(c.Integer(2), std::logic_error);  // a second top-level value
}

}  // namespace
}  // namespace mocap
