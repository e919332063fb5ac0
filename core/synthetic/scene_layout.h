// The synthetic benchmark scene: a room corner with a table, objects of several categories (some
// with named parts, one partly hidden under the table), and a ring of cameras. A seed fixes the
// layout; a preset fixes the size.
#pragma once

#include <string>
#include <vector>

#include "core/camera.h"
#include "core/registry.h"
#include "core/synthetic/primitives.h"

namespace sg::synthetic {

struct Preset {
  int width = 160, height = 120;
  int train_views = 40, test_views = 8;
  int supersampling = 3;   // rays per pixel side (anti-aliased edges, like a camera)
  int seed_points = 4000;  // COLMAP points3D
  // Surfaces textured like a real capture (wood grain, woven cloth, printed labels, a fine noise
  // octave everywhere), so that stage 1 must grow anchors to fit them.
  bool detail = false;
  std::string image_extension = ".png";
  // Non-empty: the LERF-OVS release layout, the scene in OUT/<release_scene>/ and its labels in
  // OUT/label/<release_scene>/.
  std::string release_scene;
  // Per-view ground truth (gt/) on every k-th training view and every test view: at high
  // resolution it is most of the folder's size, and purity voting needs only some views.
  int ground_truth_every = 1;
};
using PresetRegistry = Registry<Preset>;
const PresetRegistry& Presets();  // tiny, default, large, lerf

struct Part {
  std::string name;  // vocabulary name of the part ("bear nose"), or the object's category
  int object = -1;
};

struct SceneObject {
  std::string category;    // vocabulary name, also the semantic class
  bool stuff = false;      // floor and wall: semantic classes, not queryable objects
  std::vector<int> parts;  // global part indices
};

struct CameraView {
  std::string name;  // "frame_00001"
  Camera camera;
  Pose pose;
  bool test = false;
};

struct SceneLayout {
  std::vector<SceneObject> objects;
  std::vector<Part> parts;
  std::vector<Primitive> primitives;
  std::vector<CameraView> views;
  int partly_hidden_object = -1;  // the object placed partly under another
  Eigen::Vector3d light_direction = Eigen::Vector3d(0.35, 0.25, 1.0).normalized();
};

SceneLayout MakeSceneLayout(const Preset& preset, uint64_t seed);

}  // namespace sg::synthetic
