#include "core/optim/parameter_store.h"

#include <gtest/gtest.h>

#include "tests/expect_error.h"

namespace sg {
namespace {

using testing::ExpectError;

std::vector<double> Values(const TensorView& t) { return {t.data, t.data + t.size()}; }

TEST(ParameterStore, AddsAndGetsTensors) {
  ParameterStore store;
  EXPECT_EQ(store.Add("means", 2, 3, {1, 2, 3, 4, 5, 6}), 0);
  EXPECT_EQ(store.AddFilled("mlp_opacity.w1", 35, 32, 0.5), 1);
  const TensorView means = store.Get("means");
  EXPECT_EQ(means.rows, 2);
  EXPECT_EQ(means.cols, 3);
  EXPECT_EQ(means.at(1, 2), 6.0);
  EXPECT_EQ(store.Get(1).size(), 35 * 32);
  EXPECT_EQ(store.Get(1).data[100], 0.5);
  EXPECT_EQ(store.Index("mlp_opacity.w1"), 1);
  EXPECT_EQ(store.Name(0), "means");
  EXPECT_EQ(store.Names(), (std::vector<std::string>{"means", "mlp_opacity.w1"}));
  EXPECT_EQ(store.TotalSize(), 6 + 35 * 32);
  EXPECT_TRUE(store.Has("means"));
  EXPECT_FALSE(store.Has("scales"));
}

TEST(ParameterStore, AddingKeepsOtherPointersButBumpsTheLayout) {
  ParameterStore store;
  store.Add("a", 4, 4);
  const double* a = store.Get("a").data;
  const uint64_t version = store.layout_version();
  for (int i = 0; i < 50; ++i) store.Add("t" + std::to_string(i), 1, 1);
  EXPECT_EQ(store.Get("a").data, a);
  EXPECT_NE(store.layout_version(), version);
}

TEST(ParameterStore, KeepRowsGathersInOrder) {
  ParameterStore store;
  store.Add("x", 4, 2, {0, 1, 10, 11, 20, 21, 30, 31});
  const uint64_t version = store.layout_version();
  store.KeepRows("x", {3, 1});
  EXPECT_EQ(store.Get("x").rows, 2);
  EXPECT_EQ(Values(store.Get("x")), (std::vector<double>{30, 31, 10, 11}));
  EXPECT_NE(store.layout_version(), version);
  store.KeepRows("x", {});
  EXPECT_EQ(store.Get("x").rows, 0);
  EXPECT_EQ(store.Get("x").cols, 2);
}

TEST(ParameterStore, AppendRowsAddsValues) {
  ParameterStore store;
  store.Add("x", 1, 2, {1, 2});
  const double* before = store.Get("x").data;
  const uint64_t version = store.layout_version();
  store.AppendRows("x", std::vector<double>{3, 4, 5, 6});
  EXPECT_EQ(store.Get("x").rows, 3);
  EXPECT_EQ(Values(store.Get("x")), (std::vector<double>{1, 2, 3, 4, 5, 6}));
  EXPECT_NE(store.Get("x").data, before);  // reallocated: the Problem must be rebuilt
  EXPECT_NE(store.layout_version(), version);
}

TEST(ParameterStore, CompanionsFollowRowChanges) {
  ParameterStore store;
  const int x = store.AddFilled("x", 3, 2, 0.0);
  double* m = store.Companion(x, "adam.m");
  for (int k = 0; k < 6; ++k) m[k] = k + 1;
  double* count = store.Companion(x, "grad_count", 1);
  for (int k = 0; k < 3; ++k) count[k] = 10 * (k + 1);
  EXPECT_EQ(store.FindCompanion(x, "missing"), nullptr);

  store.KeepRows("x", {2, 0});
  const double* kept = store.FindCompanion(x, "adam.m");
  EXPECT_EQ((std::vector<double>(kept, kept + 4)), (std::vector<double>{5, 6, 1, 2}));
  EXPECT_EQ(store.FindCompanion(x, "grad_count")[0], 30.0);
  EXPECT_EQ(store.FindCompanion(x, "grad_count")[1], 10.0);

  store.AppendRows("x", std::vector<double>{7, 8});
  const double* grown = store.FindCompanion(x, "adam.m");
  EXPECT_EQ((std::vector<double>(grown, grown + 6)), (std::vector<double>{5, 6, 1, 2, 0, 0}));
  EXPECT_EQ(store.FindCompanion(x, "grad_count")[2], 0.0);
  ExpectError([&] { store.Companion(x, "grad_count", 2); }, "'x'", "'grad_count'", "1 columns");
}

TEST(ParameterStore, ErrorsNameTheTensor) {
  ParameterStore store;
  store.Add("means", 2, 3);
  store.Add("scales", 2, 3);
  ExpectError([&] { store.Get("rotations"); }, "unknown tensor 'rotations'", "means, scales");
  ExpectError([&] { store.Add("means", 1, 1); }, "'means'", "exists");
  ExpectError([&] { store.Add("opacity", 2, 1, {1.0}); }, "'opacity'", "1 values for shape 2 x 1");
  ExpectError([&] { store.Add("bad", -1, 3); }, "'bad'", "negative");
  ExpectError([&] { store.Add("", 1, 1); }, "empty tensor name");
  ExpectError([&] { store.KeepRows("means", {0, 2}); }, "KeepRows 'means'", "row 2 out of range");
  ExpectError([&] { store.KeepRows("means", {1, 1}); }, "'means'", "row 1 repeated");
  ExpectError([&] { store.KeepRows("colour", {0}); }, "unknown tensor 'colour'");
  ExpectError(
      [&] {
        store.AppendRows("scales", std::vector<double>{1, 2});
      },
      "AppendRows 'scales'", "not whole rows of 3 columns");
  ExpectError([&] { store.AppendRows("scales", nullptr, 2); }, "'scales'", "no values");
  ExpectError([&] { store.Get(7); }, "index 7 out of range");
  EXPECT_EQ(store.Get("means").rows, 2);  // failed calls changed nothing
}

}  // namespace
}  // namespace sg
