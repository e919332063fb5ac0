// The synthetic scene, read back through the dataset readers, is consistent with its own ground
// truth: mask ids in range, mask features nearest to their own name, amodal masks containing the
// visible ones, labels matching the visible objects.
#include <gtest/gtest.h>

#include <iostream>
#include <nlohmann/json.hpp>
#include <set>

#include "core/dataset.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/npy.h"
#include "core/synthetic/primitives.h"
#include "core/synthetic/scene_layout.h"
#include "core/synthetic/scene_writer.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

class SyntheticScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::MakeTempDir("synth") / "scene");
    synthetic::SynthOptions options;
    options.seed = 3;
    summary_ = synthetic::GenerateSyntheticScene(*dir_, options);
    dataset_ = new Dataset(LoadDataset(*dir_));
    scene_ = new nlohmann::json(nlohmann::json::parse(ReadFileBytes(*dir_ / "scene.json")));
  }
  static void TearDownTestSuite() {
    fs::remove_all(dir_->parent_path());
    delete dir_;
    delete dataset_;
    delete scene_;
  }
  static cv::Mat ObjectMask(const NpyArray& stack, int object, int H, int W) {
    return cv::Mat(H, W, CV_8U, const_cast<uint8_t*>(stack.bytes.data()) + size_t(object) * H * W);
  }
  static fs::path* dir_;
  static Dataset* dataset_;
  static nlohmann::json* scene_;
  static synthetic::SynthSummary summary_;
};
fs::path* SyntheticScene::dir_ = nullptr;
Dataset* SyntheticScene::dataset_ = nullptr;
nlohmann::json* SyntheticScene::scene_ = nullptr;
synthetic::SynthSummary SyntheticScene::summary_;

TEST_F(SyntheticScene, HasTheDefaultPresetShape) {
  const Dataset& d = *dataset_;
  EXPECT_EQ(d.format, "colmap");
  EXPECT_EQ(d.train.size(), 40u);
  EXPECT_EQ(d.test.size(), 8u);
  EXPECT_EQ(d.views[0].camera.width, 160);
  EXPECT_EQ(d.views[0].rgb.rows, 120);
  EXPECT_GT(d.seed_points.size(), 1000u);
  EXPECT_EQ(d.labels.size(), d.test.size());
  ASSERT_TRUE(d.text_features && d.class_map);
  std::set<std::string> categories;
  int with_parts = 0;
  for (const auto& o : (*scene_)["objects"]) {
    if (o["stuff"].get<bool>()) continue;
    categories.insert(o["category"].get<std::string>());
    std::set<std::string> part_names;
    for (const auto& p : o["parts"]) part_names.insert(p["name"].get<std::string>());
    with_parts += o["parts"].size() > 1;
  }
  EXPECT_GE(categories.size(), 6u);
  EXPECT_GE(categories.size(), 8u) << "about 10 objects";
  EXPECT_GE(with_parts, 3);
  EXPECT_GE((*scene_)["partly_hidden_object"].get<int>(), 0);
}

TEST_F(SyntheticScene, MaskIdsAreInRangeAndLevelsOrdered) {
  const Dataset& d = *dataset_;
  for (size_t v = 0; v < d.views.size(); ++v) {
    const LanguageMasks m = d.LanguageFor(static_cast<int>(v));  // the reader validates too
    const int rows = static_cast<int>(m.features.rows());
    ASSERT_EQ(m.features.cols(), 512);
    for (int level = 0; level < kMaskLevels; ++level) {
      double lo, hi;
      cv::minMaxLoc(m.levels[level], &lo, &hi);
      EXPECT_GE(lo, -1);
      EXPECT_LT(hi, rows);
      EXPECT_GT(m.level_count[level], 0) << d.views[v].name << " level " << level;
    }
  }
}

// Each mask that is mostly one ground-truth object (levels default, l) or part (levels s, m) has
// its feature nearest to that name's text embedding among every name of text_features.json
// (masks of 20 pixels or more).
TEST_F(SyntheticScene, MaskFeaturesAreNearestToTheirOwnName) {
  const Dataset& d = *dataset_;
  std::vector<std::string> category, part_name;
  std::vector<int> parts_of_object;
  for (const auto& o : (*scene_)["objects"]) {
    category.push_back(o["category"]);
    parts_of_object.push_back(static_cast<int>(o["parts"].size()));
    for (const auto& p : o["parts"]) {
      const int id = p["id"];
      if (static_cast<int>(part_name.size()) <= id) part_name.resize(id + 1);
      part_name[id] = p["name"];
    }
  }
  int checked = 0, wrong = 0;
  double own_cosine = 0;
  for (size_t v = 0; v < d.views.size(); ++v) {
    const std::string& name = d.views[v].name;
    const LanguageMasks m = d.LanguageFor(static_cast<int>(v));
    const cv::Mat objects = ReadLabelImage(*dir_ / "gt" / (name + "_instance.png")) - 1;
    const cv::Mat parts = ReadLabelImage(*dir_ / "gt" / (name + "_part.png")) - 1;
    for (int level = 0; level < kMaskLevels; ++level) {
      const bool part_level = level == kLevelSmall || level == kLevelMiddle;
      std::map<int, std::map<int, int>> votes;  // mask -> gt id -> pixels
      for (int k = 0; k < m.levels[level].rows * m.levels[level].cols; ++k) {
        const int id = m.levels[level].ptr<int>()[k];
        if (id < 0) continue;
        const int o = objects.ptr<int>()[k];
        const int gt =
            part_level && o >= 0 && parts_of_object[o] > 1 ? 1000 + parts.ptr<int>()[k] : o;
        ++votes[id][gt];
      }
      for (const auto& [id, counts] : votes) {
        int total = 0, best = -1, best_count = 0;
        for (const auto& [gt, c] : counts) {
          total += c;
          if (c > best_count) best = gt, best_count = c;
        }
        // Masks of a few pixels are boundary jitter more than object; the hierarchy ignores them
        // too.
        if (best < 0 || best_count < 0.8 * total || total < 20) continue;
        const std::string& expected = best >= 1000 ? part_name[best - 1000] : category[best];
        Eigen::VectorXf sims = d.text_features->embeddings * m.features.row(id).transpose();
        int nearest;
        sims.maxCoeff(&nearest);
        ++checked;
        own_cosine += sims[d.text_features->Find(expected)];
        if (d.text_features->names[nearest] != expected) {
          ++wrong;
          ADD_FAILURE() << name << " level " << level << " mask " << id << ": expected '"
                        << expected << "', nearest '" << d.text_features->names[nearest] << "'";
        }
      }
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_EQ(wrong, 0);
  // CLIP image embeddings sit far from the text embedding of their name (cosine about 0.3).
  own_cosine /= checked;
  EXPECT_GT(own_cosine, 0.2);
  EXPECT_LT(own_cosine, 0.45);
  std::cout << "mean cosine of a mask feature to its own name: " << own_cosine << "\n";
}

TEST_F(SyntheticScene, AmodalMasksContainVisibleMasks) {
  const Dataset& d = *dataset_;
  const int hidden = (*scene_)["partly_hidden_object"];
  int views_with_hidden_part = 0;
  for (const View& view : d.views) {
    const NpyArray visible = ReadNpy(*dir_ / "gt" / (view.name + "_visible.npy"));
    const NpyArray amodal = ReadNpy(*dir_ / "gt" / (view.name + "_amodal.npy"));
    ASSERT_EQ(visible.shape, amodal.shape);
    const int H = view.camera.height, W = view.camera.width;
    for (int o = 0; o < static_cast<int>(visible.shape[0]); ++o) {
      const cv::Mat vis = ObjectMask(visible, o, H, W), amo = ObjectMask(amodal, o, H, W);
      EXPECT_EQ(cv::countNonZero(vis & ~amo), 0) << view.name << " object " << o;
    }
    const int v = cv::countNonZero(ObjectMask(visible, hidden, H, W));
    const int a = cv::countNonZero(ObjectMask(amodal, hidden, H, W));
    views_with_hidden_part += v > 0 && a > v * 1.2;
  }
  EXPECT_GE(views_with_hidden_part, 5) << "the partly hidden object should be partly hidden";
}

TEST_F(SyntheticScene, LabelsMatchVisibleObjectsAndSemanticClasses) {
  const Dataset& d = *dataset_;
  for (int v : d.test) {
    const View& view = d.views[v];
    const NpyArray visible = ReadNpy(*dir_ / "gt" / (view.name + "_visible.npy"));
    const auto masks = d.labels.at(view.name).CategoryMasks();
    for (const auto& o : (*scene_)["objects"]) {
      if (o["stuff"].get<bool>()) continue;
      const cv::Mat vis = ObjectMask(visible, o["id"], view.camera.height, view.camera.width) > 0;
      const auto it = masks.find(o["category"]);
      if (cv::countNonZero(vis) < 10) continue;
      ASSERT_NE(it, masks.end()) << view.name << " lacks " << o["category"];
      const cv::Mat label = it->second > 0;
      const double iou = double(cv::countNonZero(label & vis)) / cv::countNonZero(label | vis);
      EXPECT_GT(iou, 0.75) << view.name << " " << o["category"];
    }
    const cv::Mat semantic = d.SemanticFor(v);
    const cv::Mat objects = ReadLabelImage(*dir_ / "gt" / (view.name + "_instance.png")) - 1;
    for (int k = 0; k < semantic.rows * semantic.cols; ++k) {
      const int o = objects.ptr<int>()[k];
      const int expected = o < 0 ? d.class_map->ignore_label
                                 : d.class_map->Find((*scene_)["objects"][o]["category"]);
      ASSERT_EQ(semantic.ptr<int>()[k], expected);
    }
  }
}

TEST(SyntheticSceneSeeds, SameSeedSameBytesOtherSeedOtherLayout) {
  const fs::path root = testing::MakeTempDir("synth_seeds");
  synthetic::SynthOptions options;
  options.preset = "tiny";
  options.seed = 11;
  synthetic::GenerateSyntheticScene(root / "a", options);
  synthetic::GenerateSyntheticScene(root / "b", options);
  options.seed = 12;
  synthetic::GenerateSyntheticScene(root / "c", options);
  for (const char* file :
       {"images/frame_00001.png", "language_features/frame_00001_f.npy", "sparse/0/points3D.txt"})
    EXPECT_EQ(ReadFileBytes(root / "a" / file), ReadFileBytes(root / "b" / file)) << file;
  EXPECT_NE(ReadFileBytes(root / "a" / "images/frame_00001.png"),
            ReadFileBytes(root / "c" / "images/frame_00001.png"));
  EXPECT_NE(ReadFileBytes(root / "a" / "gt/frame_00001_instance.png"),
            ReadFileBytes(root / "c" / "gt/frame_00001_instance.png"));
  // An existing folder is not overwritten unless asked, and nothing is left behind.
  EXPECT_THROW(synthetic::GenerateSyntheticScene(root / "a", options), Error);
  options.preset = "no-such-preset";
  EXPECT_THROW(synthetic::GenerateSyntheticScene(root / "d", options), Error);
  EXPECT_FALSE(fs::exists(root / "d"));
  fs::remove_all(root);
}

TEST(SyntheticScenePresets, LerfIsPaperSizedAndInTheReleaseLayout) {
  const synthetic::Preset& lerf = synthetic::Presets().Require("lerf", "test");
  EXPECT_EQ(lerf.width, 986);
  EXPECT_EQ(lerf.height, 728);
  EXPECT_GE(lerf.train_views, 150);
  EXPECT_EQ(lerf.test_views, 6);
  EXPECT_TRUE(lerf.detail);
  EXPECT_EQ(lerf.image_extension, ".jpg");
  EXPECT_FALSE(lerf.release_scene.empty());
}

TEST(SyntheticScenePresets, DetailChangesTexturesNotTheLayout) {
  synthetic::Preset plain = synthetic::Presets().Require("tiny", "test");
  synthetic::Preset detailed = plain;
  detailed.detail = true;
  const synthetic::SceneLayout a = synthetic::MakeSceneLayout(plain, 5);
  const synthetic::SceneLayout b = synthetic::MakeSceneLayout(detailed, 5);
  ASSERT_EQ(a.objects.size(), b.objects.size());
  ASSERT_EQ(a.parts.size(), b.parts.size());  // the mug's label belongs to its body
  ASSERT_EQ(a.views.size(), b.views.size());
  for (size_t v = 0; v < a.views.size(); ++v)
    EXPECT_TRUE(a.views[v].pose.t.isApprox(b.views[v].pose.t)) << v;
  // Same objects at the same places; the detailed scene adds one primitive (the label).
  ASSERT_EQ(b.primitives.size(), a.primitives.size() + 1);
  std::set<synthetic::Pattern> patterns;
  for (const synthetic::Primitive& p : b.primitives) {
    patterns.insert(p.pattern);
    EXPECT_GT(p.fine_detail, 0);
  }
  for (const synthetic::Pattern p : {synthetic::Pattern::kWoodGrain, synthetic::Pattern::kCloth,
                                     synthetic::Pattern::kPrintedLabel})
    EXPECT_TRUE(patterns.count(p)) << static_cast<int>(p);
}

TEST(SyntheticScenePresets, TexturePatternsStayInRangeAndVary) {
  for (const synthetic::Pattern pattern :
       {synthetic::Pattern::kWoodGrain, synthetic::Pattern::kCloth,
        synthetic::Pattern::kPrintedLabel}) {
    synthetic::Primitive p;
    p.shape = synthetic::Shape::kCylinder;
    p.color_a = {0.9f, 0.9f, 0.8f};
    p.color_b = {0.1f, 0.1f, 0.2f};
    p.pattern = pattern;
    p.pattern_frequency = 30;
    p.fine_detail = 0.3;
    float lo = 1, hi = 0;
    for (int k = 0; k < 2000; ++k) {
      const double a = 0.0031 * k, z = -0.9 + 0.0009 * k;
      const Eigen::Vector3f c = p.Albedo({std::cos(a), std::sin(a), z});
      EXPECT_TRUE((c.array() >= 0).all() && (c.array() <= 1).all());
      lo = std::min(lo, c.x());
      hi = std::max(hi, c.x());
    }
    EXPECT_GT(hi - lo, 0.3f) << static_cast<int>(pattern);  // both colours appear
  }
}

TEST(SyntheticScenePresets, ReleaseLayoutIsFoundWithoutSettings) {
  synthetic::Preset preset = synthetic::Presets().Require("tiny", "test");
  preset.detail = true;
  preset.image_extension = ".jpg";
  preset.release_scene = "room";
  preset.ground_truth_every = 3;
  const fs::path root = testing::MakeTempDir("synth_release") / "release";
  synthetic::SynthOptions options;
  options.preset = "tiny-release";
  const synthetic::SynthSummary summary = synthetic::GenerateSyntheticScene(root, preset, options);
  EXPECT_EQ(summary.scene, root / "room");
  EXPECT_TRUE(fs::exists(root / "room" / "images" / "frame_00001.jpg"));
  EXPECT_TRUE(fs::is_directory(root / "room" / "sparse" / "0"));
  EXPECT_FALSE(fs::exists(root / "room" / "split.json"));  // the release has none
  EXPECT_FALSE(fs::exists(root / "room" / "label"));
  // The labels sit beside the scenes, each frame's JSON with a copy of its image.
  const Dataset d = LoadDataset(root / "room");
  ASSERT_EQ(d.labels.size(), static_cast<size_t>(preset.test_views));
  for (const auto& [name, label] : d.labels) {
    EXPECT_TRUE(fs::exists(root / "label" / "room" / (name + ".jpg"))) << name;
    EXPECT_EQ(label.image_name, name + ".jpg");
    EXPECT_EQ(label.width, preset.width);
  }
  EXPECT_EQ(d.test.size(), d.labels.size());  // labelled frames are the evaluated ones
  EXPECT_EQ(d.views.front().rgb.cols, preset.width);
  // Every image trains (the LERF-OVS protocol); ground truth on every labelled view and every
  // third other view.
  EXPECT_EQ(d.train.size(), d.views.size());
  int with_truth = 0;
  for (int v : d.train)
    if (!d.labels.count(d.views[v].name))
      with_truth += fs::exists(root / "room" / "gt" / (d.views[v].name + "_instance.png"));
  EXPECT_EQ(with_truth, (preset.train_views + 2) / 3);
  for (int v : d.test)
    EXPECT_TRUE(fs::exists(root / "room" / "gt" / (d.views[v].name + "_amodal.npy")));
  fs::remove_all(root.parent_path());
}

}  // namespace
}  // namespace sg
