#include "core/mask_hierarchy.h"

#include <gtest/gtest.h>

#include "core/error.h"

namespace sg {
namespace {

cv::Mat Rect(int x0, int y0, int x1, int y1) {  // inclusive corners on a 10x10 image
  cv::Mat m = cv::Mat::zeros(10, 10, CV_8U);
  m(cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1)) = 1;
  return m;
}

// Object A (left half) with part B (its top half) and part E (its bottom half, poking one pixel
// out of A: 25 of 26 pixels inside, above the 90% containment, so A absorbs that pixel);
// object C (right 4 columns) with part D covering C but two pixels.
class HandMadeMasks : public ::testing::Test {
 protected:
  void SetUp() override {
    const cv::Mat A = Rect(0, 0, 4, 9), B = Rect(0, 0, 4, 4), C = Rect(6, 0, 9, 9);
    cv::Mat E = Rect(0, 5, 4, 9);
    E.at<uint8_t>(5, 5) = 1;
    cv::Mat D = C.clone();
    D.at<uint8_t>(0, 9) = D.at<uint8_t>(1, 9) = 0;
    masks_ = {B, C, E, A, D};  // deliberately not sorted by area
  }
  std::vector<cv::Mat> masks_;
};

TEST_F(HandMadeMasks, InstancesAreTheOutermostMasks) {
  MaskHierarchyOptions options;
  options.min_patch_pixels = 1;
  const MaskHierarchy h = BuildMaskHierarchy(masks_, options);
  ASSERT_EQ(h.num_instances, 2);
  const int a = h.instance_ids.at<int>(0, 0), c = h.instance_ids.at<int>(0, 9);
  EXPECT_NE(a, c);
  EXPECT_EQ(h.instance_source[a], 3);  // mask A
  EXPECT_EQ(h.instance_source[c], 1);  // mask C
  EXPECT_EQ(h.instance_ids.at<int>(5, 5), a) << "E's outlying pixel joins A";
  EXPECT_EQ(h.instance_ids.at<int>(0, 5), -1);
  EXPECT_EQ(cv::countNonZero(h.instance_ids == a), 51);
  EXPECT_EQ(cv::countNonZero(h.instance_ids == c), 40);
}

TEST_F(HandMadeMasks, PatchesAndCorrelation) {
  MaskHierarchyOptions options;
  options.min_patch_pixels = 1;
  const MaskHierarchy h = BuildMaskHierarchy(masks_, options);
  ASSERT_EQ(h.num_patches, 4);  // {A,B}, {A,E}, {C,D}, {C}
  const int ab = h.patch_ids.at<int>(0, 0), ae = h.patch_ids.at<int>(9, 0);
  const int cd = h.patch_ids.at<int>(9, 9), c_only = h.patch_ids.at<int>(0, 9);
  EXPECT_EQ(h.patch_ids.at<int>(5, 5), ae);
  EXPECT_EQ(h.patch_pixels[ab], 25);
  EXPECT_EQ(h.patch_pixels[ae], 26);
  EXPECT_EQ(h.patch_pixels[cd], 38);
  EXPECT_EQ(h.patch_pixels[c_only], 2);
  EXPECT_EQ(h.correlation(ab, ab), 2);
  EXPECT_EQ(h.correlation(c_only, c_only), 1);
  EXPECT_EQ(h.correlation(ab, ae), 1);      // share A
  EXPECT_EQ(h.correlation(cd, c_only), 1);  // share C
  EXPECT_EQ(h.correlation(ab, cd), 0);
  EXPECT_EQ(h.patch_instance[ab], h.instance_ids.at<int>(0, 0));
  EXPECT_EQ(h.patch_instance[c_only], h.instance_ids.at<int>(0, 9));
  EXPECT_EQ((h.correlation - h.correlation.transpose()).cwiseAbs().sum(), 0);
}

TEST_F(HandMadeMasks, SmallPatchesAreIgnored) {
  const MaskHierarchy h = BuildMaskHierarchy(masks_, MaskHierarchyOptions{0.9, 20});
  EXPECT_EQ(h.num_patches, 3);
  EXPECT_EQ(h.patch_ids.at<int>(0, 9), -1);
  EXPECT_GE(h.patch_ids.at<int>(9, 9), 0);
}

TEST_F(HandMadeMasks, BelowContainmentStaysSeparate) {
  // At 99% containment E (25/26 inside A) is not nested: it becomes an instance of its own and,
  // being smaller, takes its pixels from A.
  const MaskHierarchy h = BuildMaskHierarchy(masks_, MaskHierarchyOptions{0.99, 1});
  EXPECT_EQ(h.num_instances, 3);
  EXPECT_NE(h.instance_ids.at<int>(9, 0), h.instance_ids.at<int>(0, 0));
  EXPECT_EQ(h.instance_ids.at<int>(5, 5), h.instance_ids.at<int>(9, 0));
}

TEST(MaskHierarchy, RejectsBadInput) {
  EXPECT_THROW(BuildMaskHierarchy({}), Error);
  EXPECT_THROW(BuildMaskHierarchy({cv::Mat::zeros(4, 4, CV_8U), cv::Mat::zeros(5, 4, CV_8U)}),
               Error);
  EXPECT_THROW(BuildMaskHierarchy({cv::Mat::zeros(4, 4, CV_32S)}), Error);
}

TEST(MaskHierarchy, MasksFromLevelsPutsEachIdInItsMask) {
  LanguageMasks m;
  for (auto& level : m.levels) level = cv::Mat(2, 2, CV_32S, cv::Scalar(-1));
  m.levels[0].at<int>(0, 0) = 0;
  m.levels[3].at<int>(0, 0) = 1;
  m.levels[3].at<int>(1, 1) = 1;
  m.features = FeatureMatrix::Ones(2, 4);
  const std::vector<cv::Mat> masks = MasksFromLevels(m);
  ASSERT_EQ(masks.size(), 2u);
  EXPECT_EQ(cv::countNonZero(masks[0]), 1);
  EXPECT_EQ(cv::countNonZero(masks[1]), 2);
}

}  // namespace
}  // namespace sg
