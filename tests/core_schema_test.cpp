#include <gtest/gtest.h>

#include <cstdint>

#include "core/columns.h"
#include "core/env.h"
#include "core/obs_layout.h"
#include "core/schema.h"

namespace curricullm {
namespace {

Schema test_schema() {
  return Schema({{"command", 3, "m/s", {1.5f, 1.5f, 0.3f}, "cmd"},
                 {"is_alive", 1, "", {1.0f}, "alive"},
                 {"joint_vel", 12, "rad/s", {0.1f}, "qd"}});
}

TEST(Schema, ColumnsFollowDeclarationOrder) {
  Schema s = test_schema();
  EXPECT_EQ(s.num_variables(), 3);
  EXPECT_EQ(s.num_columns(), 16);
  EXPECT_EQ(s.column_of("command"), 0);
  EXPECT_EQ(s.column_of("is_alive"), 3);
  EXPECT_EQ(s.column_of("joint_vel"), 4);
  EXPECT_EQ(s.column_name(2), "command[2]");
  EXPECT_EQ(s.column_name(3), "is_alive");
  EXPECT_EQ(s.column_name(15), "joint_vel[11]");
  EXPECT_EQ(s.find("nope"), -1);
  EXPECT_FLOAT_EQ(s.variables()[0].scale(2), 0.3f);
  EXPECT_FLOAT_EQ(s.variables()[2].scale(7), 0.1f);
}

TEST(Schema, RejectsBadDeclarations) {
  auto message = [](std::vector<Variable> v) {
    try {
      Schema s(std::move(v));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({{"2fast", 1, "", {1}, ""}}),
            "schema: variable name '2fast' is not a C identifier");
  EXPECT_EQ(message({{"a", 0, "", {1}, ""}}), "schema: variable 'a' has width 0 (must be 1..64)");
  EXPECT_EQ(message({{"a", 1, "", {0}, ""}}),
            "schema: variable 'a' has scale 0.000000 (must be finite and > 0)");
  EXPECT_EQ(message({{"a", 3, "", {1, 2}, ""}}),
            "schema: variable 'a' has 2 scales for width 3 (must be 1 or the width)");
  EXPECT_EQ(message({{"a", 1, "", {1}, ""}, {"a", 2, "", {1}, ""}}),
            "schema: variable 'a' is declared twice");
  EXPECT_THROW(test_schema().column_of("missing"), std::out_of_range);
}

// Envs index their variables by an enum; indexed_schema places each variable at its tag, so the
// enum and the declaration cannot disagree, and a wrong tag set is caught at construction.
TEST(Schema, IndexedSchemaPlacesEachVariableAtItsTag) {
  Schema s = indexed_schema(
      "toy", 3,
      {{2, {"c", 1, "", {1}, ""}}, {0, {"a", 2, "", {1}, ""}}, {1, {"b", 1, "", {1}, ""}}});
  ASSERT_EQ(s.num_variables(), 3);
  EXPECT_EQ(s.variables()[0].name, "a");
  EXPECT_EQ(s.variables()[1].name, "b");
  EXPECT_EQ(s.variables()[2].name, "c");
  EXPECT_EQ(s.first_column(2), 3);
  auto message = [](int count, std::vector<IndexedVariable> v) {
    try {
      indexed_schema("toy", count, v);
    } catch (const std::logic_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(3, {{0, {"a", 1, "", {1}, ""}}, {1, {"b", 1, "", {1}, ""}}}),
            "toy: 2 schema variables for 3 indices");
  EXPECT_EQ(message(2, {{0, {"a", 1, "", {1}, ""}}, {0, {"b", 1, "", {1}, ""}}}),
            "toy: schema variable 'b' has index 0 (indices must be 0..1, each once)");
  EXPECT_EQ(message(2, {{0, {"a", 1, "", {1}, ""}}, {2, {"b", 1, "", {1}, ""}}}),
            "toy: schema variable 'b' has index 2 (indices must be 0..1, each once)");
}

TEST(Schema, FingerprintChangesWithScaleAndWidth) {
  Schema a = test_schema();
  Schema b({{"command", 3, "m/s", {1.5f, 1.5f, 0.31f}, "cmd"},
            {"is_alive", 1, "", {1.0f}, "alive"},
            {"joint_vel", 12, "rad/s", {0.1f}, "qd"}});
  EXPECT_EQ(a.fingerprint(), test_schema().fingerprint());
  EXPECT_NE(a.fingerprint(), b.fingerprint());
}

// A protocol's view (rescaled_schema): other scales over the same columns, stored scales kept.
TEST(Schema, RescaledSchemaShowsOtherScalesOverTheSameColumns) {
  const Schema stored = test_schema();
  const Schema view =
      rescaled_schema(stored, {{"command", {1.5f, 1.5f, 0.6f}}, {"joint_vel", {0.4f}}});
  EXPECT_EQ(view.num_columns(), stored.num_columns());
  EXPECT_EQ(view.column_of("joint_vel"), stored.column_of("joint_vel"));
  EXPECT_EQ(view.variables()[0].scale(2), 0.6f);
  EXPECT_EQ(view.storage_scale(0, 2), 0.3f);
  EXPECT_EQ(view.view_factor(0, 2), 2.0f);
  EXPECT_EQ(view.view_factor(0, 0), 1.0f);
  EXPECT_EQ(view.view_factor(1, 0), 1.0f);  // not overridden: no storage part
  EXPECT_TRUE(view.storage_scales(1).empty());
  const std::vector<float> factors = view.view_factors();
  ASSERT_EQ(factors.size(), 16u);
  EXPECT_EQ(factors[2], 2.0f);
  EXPECT_EQ(factors[3], 1.0f);
  EXPECT_EQ(factors[4], 0.4f / 0.1f);
  for (float f : stored.view_factors()) EXPECT_EQ(f, 1.0f);
  // A view hashes apart from its storage and from a plain schema declaring the view's scales.
  const Schema plain({{"command", 3, "m/s", {1.5f, 1.5f, 0.6f}, "cmd"},
                      {"is_alive", 1, "", {1.0f}, "alive"},
                      {"joint_vel", 12, "rad/s", {0.4f}, "qd"}});
  EXPECT_NE(view.fingerprint(), stored.fingerprint());
  EXPECT_NE(view.fingerprint(), plain.fingerprint());
  EXPECT_EQ(rescaled_schema(stored, {}).fingerprint(), stored.fingerprint());
  // A view of a view keeps the columns' (first) storage scales.
  const Schema twice = rescaled_schema(view, {{"joint_vel", {0.2f}}});
  EXPECT_EQ(twice.storage_scale(2, 0), 0.1f);
  EXPECT_EQ(twice.view_factor(2, 0), 0.2f / 0.1f);
  auto message = [&](std::vector<ScaleOverride> o) {
    try {
      rescaled_schema(stored, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({{"nope", {1.0f}}}), "schema: no variable named 'nope' to rescale");
  EXPECT_EQ(message({{"is_alive", {2.0f}}, {"is_alive", {3.0f}}}),
            "schema: variable 'is_alive' is rescaled twice");
  EXPECT_EQ(message({{"command", {1.0f, 2.0f}}}),
            "schema: variable 'command' has 2 scales for width 3 (must be 1 or the width)");
  EXPECT_EQ(message({{"command", {0.0f}}}),
            "schema: variable 'command' has scale 0.000000 (must be finite and > 0)");
}

TEST(ColumnStore, ColumnsAre64ByteAlignedAndZeroed) {
  for (int rows : {1, 15, 16, 17, 1000}) {
    ColumnStore c(16, rows);
    EXPECT_EQ(c.stride() % 16, 0u);
    EXPECT_GE(c.stride(), static_cast<size_t>(rows));
    for (int k = 0; k < 16; ++k) {
      EXPECT_EQ(reinterpret_cast<uintptr_t>(c.column(k)) % 64, 0u) << "column " << k;
      EXPECT_EQ(c.column_pointers()[k], c.column(k));
      for (int r = 0; r < rows; ++r) EXPECT_EQ(c.at(k, r), 0.0f);
    }
    c.at(3, rows - 1) = 2.5f;
    EXPECT_EQ(c.column(3)[rows - 1], 2.5f);
  }
}

TEST(ObsLayout, FieldsTileTheObservationInDeclarationOrder) {
  ObsLayout l({{"grip_pos", 3, ""}, {"gripper_state", 2, ""}, {"desired_goal", 3, ""}});
  EXPECT_EQ(l.dim(), 8);
  EXPECT_EQ(l.num_fields(), 3);
  EXPECT_EQ(l.offset(1), 3);
  EXPECT_EQ(l.offset_of("desired_goal"), 5);
  EXPECT_EQ(l.find("nope"), -1);
  try {
    l.offset_of("achieved_goal");
    FAIL() << "no throw";
  } catch (const std::out_of_range& e) {
    EXPECT_STREQ(e.what(),
                 "observation has no field 'achieved_goal' (fields: grip_pos, gripper_state, "
                 "desired_goal)");
  }
  float obs[8];
  ObsRow row(l, obs);
  const float goal[3] = {1, 2, 3};
  row.set(2, goal);
  row.set(0, 1, 7.0f);
  EXPECT_EQ(obs[5], 1.0f);
  EXPECT_EQ(obs[7], 3.0f);
  EXPECT_EQ(obs[1], 7.0f);
}

TEST(ObsLayout, RejectsBadFieldsAndMismatchedTags) {
  auto message = [](std::vector<ObsField> f) {
    try {
      ObsLayout l(std::move(f));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({{"a", 0, ""}}), "observation: field 'a' has width 0 (must be >= 1)");
  EXPECT_EQ(message({{"a", 1, ""}, {"a", 2, ""}}), "observation: field 'a' is declared twice");
  EXPECT_EQ(message({{"1x", 1, ""}}), "observation: field name '1x' is not a C identifier");
  try {
    indexed_obs_layout("toy", 2, {{0, {"a", 1, ""}}, {0, {"b", 1, ""}}});
    FAIL() << "no throw";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(),
                 "toy: observation field 'b' has index 0 (indices must be 0..1, each once)");
  }
  ObsLayout l = indexed_obs_layout("toy", 2, {{1, {"b", 2, ""}}, {0, {"a", 1, ""}}});
  EXPECT_EQ(l.offset_of("b"), 1);
}

}  // namespace
// Episode metrics are declared like the schema: each name tagged with the index env code
// writes it at, so the names' order is the enum's whatever order they are listed in.
TEST(EpisodeMetrics, NamesFollowTheirTagsAndAGapOrATwiceUsedIndexIsRefused) {
  enum { kB, kA, kNum };
  EXPECT_EQ(indexed_metric_names("toy", kNum, {{kA, {"a"}}, {kB, {"b"}}}),
            (std::vector<std::string>{"b", "a"}));
  try {
    indexed_metric_names("toy", kNum, {{kA, {"a"}}, {kA, {"b"}}});
    ADD_FAILURE() << "accepted";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "toy: episode metric 'b' has index 1 (indices must be 0..1, each once)");
  }
  EXPECT_THROW(indexed_metric_names("toy", kNum, {{kA, {"a"}}}), std::logic_error);
  EnvSpec spec;
  spec.name = "toy";
  spec.metric_names = {"b", "a"};
  EXPECT_EQ(metric_index(spec, "a"), 1);
  try {
    metric_index(spec, "c");
    ADD_FAILURE() << "accepted";
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "toy: no episode metric 'c'");
  }
}

}  // namespace curricullm
