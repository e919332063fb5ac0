#include "core/model/stage1_renderer.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/model/anchor_model.h"
#include "tests/small_stage1_model.h"

namespace sg {
namespace {

// Drawing only some anchors decodes only those: the render equals that of a model holding the
// kept anchors alone, bit for bit, and keeping none draws nothing.
TEST(RenderAnchorValues, KeptAnchorsRenderAsAModelOfThemAlone) {
  testing::SmallStage1Model m(3, 9);
  const int n = m.anchors();
  RowMatrix<float> values(n, 2);
  std::vector<uint8_t> keep(n, 0);
  std::vector<int> kept;
  for (int a = 0; a < n; ++a) {
    values.row(a) << 0.1f * float(a), 1.0f - 0.05f * float(a);
    if (a % 3 != 1) keep[a] = 1, kept.push_back(a);
  }
  std::vector<float> alpha;
  const std::vector<float> image =
      RenderAnchorValues(m.store, m.camera, values, nullptr, &keep, &alpha);

  ParameterStore alone;
  for (const std::string& name : AnchorModel::TensorNames()) {
    const TensorView v = m.store.Get(name);
    alone.Add(name, v.rows, v.cols, std::vector<double>(v.data, v.data + v.size()));
  }
  for (const std::string& name : AnchorModel::PerAnchorTensors()) alone.KeepRows(name, kept);
  RowMatrix<float> kept_values(kept.size(), 2);
  for (size_t i = 0; i < kept.size(); ++i) kept_values.row(i) = values.row(kept[i]);
  std::vector<float> alone_alpha;
  const std::vector<float> alone_image =
      RenderAnchorValues(alone, m.camera, kept_values, nullptr, nullptr, &alone_alpha);
  EXPECT_EQ(image, alone_image);
  EXPECT_EQ(alpha, alone_alpha);
  float drawn = 0;
  for (float a : alpha) drawn += a;
  EXPECT_GT(drawn, 1.0f);  // the kept anchors cover some pixels

  const std::vector<uint8_t> none(n, 0);
  std::vector<float> none_alpha;
  RenderAnchorValues(m.store, m.camera, values, nullptr, &none, &none_alpha);
  EXPECT_EQ(none_alpha, std::vector<float>(alpha.size(), 0.0f));
}

}  // namespace
}  // namespace sg
