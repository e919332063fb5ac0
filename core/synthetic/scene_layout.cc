#include "core/synthetic/scene_layout.h"

#include <cmath>
#include <random>

#include "core/error.h"

namespace sg::synthetic {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3f;
constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d RotZ(double a) {
  return Eigen::AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix();
}

class Builder {
 public:
  Builder(SceneLayout* layout, uint64_t seed, bool detail)
      : s_(layout), rng_(seed), detail_(detail) {}
  bool detail() const { return detail_; }

  double Uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  Vector3f Jitter(const Vector3f& c, float amount = 0.06f) {
    Vector3f out = c;
    for (int k = 0; k < 3; ++k)
      out[k] = std::clamp(out[k] + static_cast<float>(Uniform(-amount, amount)), 0.02f, 0.98f);
    return out;
  }

  int Object(const std::string& category, bool stuff = false) {
    s_->objects.push_back({category, stuff, {}});
    return static_cast<int>(s_->objects.size()) - 1;
  }
  int Part(int object, const std::string& name) {
    s_->parts.push_back({name, object});
    const int id = static_cast<int>(s_->parts.size()) - 1;
    s_->objects[object].parts.push_back(id);
    return id;
  }
  void Add(int part, Shape shape, const Vector3d& center, const Vector3d& half,
           const Eigen::Matrix3d& rotation, const Vector3f& a, const Vector3f& b, Pattern pattern,
           double frequency) {
    Primitive p;
    p.shape = shape;
    p.center = center;
    p.half = half;
    p.rotation = rotation;
    p.color_a = a;
    p.color_b = b;
    p.pattern = pattern;
    p.pattern_frequency = frequency;
    p.part = part;
    p.object = s_->parts[part].object;
    p.fine_detail = detail_ ? 0.3 : 0.0;
    s_->primitives.push_back(p);
  }

 private:
  SceneLayout* s_;
  std::mt19937_64 rng_;
  bool detail_;
};

// Placement frame of a table-top object: position on the top and a heading.
struct Spot {
  Vector3d base;  // point on the supporting surface
  Eigen::Matrix3d R;
  Vector3d At(double x, double y, double z) const { return base + R * Vector3d(x, y, z); }
};

Preset Sized(int width, int height, int train_views, int test_views, int supersampling,
             int seed_points) {
  Preset p;
  p.width = width;
  p.height = height;
  p.train_views = train_views;
  p.test_views = test_views;
  p.supersampling = supersampling;
  p.seed_points = seed_points;
  return p;
}

}  // namespace

const PresetRegistry& Presets() {
  static const PresetRegistry registry = [] {
    PresetRegistry r("scene preset");
    r.Add("tiny", "64x48, 8 train + 2 test views: unit tests", Sized(64, 48, 8, 2, 2, 800));
    r.Add("default", "160x120, 40 train + 8 test views: the demo, trains in minutes",
          Sized(160, 120, 40, 8, 3, 4000));
    r.Add("large", "400x300, 100 train + 20 test views: benchmarks",
          Sized(400, 300, 100, 20, 2, 20000));
    Preset lerf = Sized(986, 728, 150, 6, 2, 120000);
    lerf.detail = true;
    lerf.image_extension = ".jpg";
    lerf.release_scene = "tabletop";
    lerf.ground_truth_every = 5;
    r.Add("lerf",
          "986x728, 150 train views + 6 labelled frames, textured, in the LERF-OVS release "
          "layout: paper scale",
          lerf);
    return r;
  }();
  return registry;
}

SceneLayout MakeSceneLayout(const Preset& preset, uint64_t seed) {
  SceneLayout s;
  Builder b(&s, seed, preset.detail);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();

  // Room: floor and two walls (stuff classes of the ScanNet protocol).
  const int floor = b.Object("floor", true);
  // With detail the floor is a woven carpet.
  b.Add(b.Part(floor, "floor"), Shape::kBox, {0, 0, -0.05}, {4, 4, 0.05}, I,
        b.Jitter({0.62f, 0.55f, 0.45f}), b.Jitter({0.45f, 0.40f, 0.33f}),
        b.detail() ? Pattern::kCloth : Pattern::kChecker, b.detail() ? 40.0 : 2.0);
  const int wall = b.Object("wall", true);
  const int wall_part = b.Part(wall, "wall");
  const Vector3f wall_a = b.Jitter({0.80f, 0.80f, 0.74f}), wall_b = b.Jitter({0.68f, 0.70f, 0.66f});
  b.Add(wall_part, Shape::kBox, {-2.1, 0, 1.5}, {0.05, 4, 1.5}, I, wall_a, wall_b, Pattern::kNoise,
        3.0);
  b.Add(wall_part, Shape::kBox, {0, -2.1, 1.5}, {4, 0.05, 1.5}, I, wall_a, wall_b, Pattern::kNoise,
        3.0);

  // Table: top and four legs, each a part.
  const int table = b.Object("table");
  const double top_z = 0.58, top_h = 0.03, tx = 0.8, ty = 0.5;
  const Vector3f wood_a = b.Jitter({0.55f, 0.35f, 0.18f}), wood_b = b.Jitter({0.40f, 0.24f, 0.12f});
  b.Add(b.Part(table, "table"), Shape::kBox, {0, 0, top_z - top_h}, {tx, ty, top_h}, I, wood_a,
        wood_b, b.detail() ? Pattern::kWoodGrain : Pattern::kStripes, b.detail() ? 24.0 : 9.0);
  for (int k = 0; k < 4; ++k) {
    const double lx = (k & 1 ? 1 : -1) * (tx - 0.08), ly = (k & 2 ? 1 : -1) * (ty - 0.08);
    const double leg_h = (top_z - 2 * top_h) / 2;
    b.Add(b.Part(table, "table"), Shape::kCylinder, {lx, ly, leg_h}, {0.04, 0.04, leg_h}, I, wood_b,
          wood_a, b.detail() ? Pattern::kWoodGrain : Pattern::kNoise, b.detail() ? 20.0 : 12.0);
  }

  // Sheep on the floor, partly under the table's front edge: the table top hides its back from
  // the higher views, which is what the amodal (unoccluded) masks measure.
  {
    const int sheep = b.Object("sheep");
    s.partly_hidden_object = sheep;
    const double heading = b.Uniform(-0.5, 0.5);
    const Spot spot{{b.Uniform(-0.25, 0.35), ty - b.Uniform(0.02, 0.12), 0}, RotZ(heading)};
    const Vector3f wool = b.Jitter({0.93f, 0.92f, 0.86f}, 0.03f),
                   wool2 = b.Jitter({0.80f, 0.78f, 0.72f}, 0.03f);
    const Vector3f dark = b.Jitter({0.15f, 0.13f, 0.12f}, 0.03f);
    const Eigen::Matrix3d R = spot.R;
    b.Add(b.Part(sheep, "sheep"), Shape::kEllipsoid, spot.At(0, 0, 0.30), {0.24, 0.14, 0.13}, R,
          wool, wool2, Pattern::kNoise, 25.0);
    b.Add(b.Part(sheep, "sheep"), Shape::kEllipsoid, spot.At(0.26, 0, 0.38), {0.08, 0.06, 0.07}, R,
          dark, wool2, Pattern::kNoise, 20.0);
    const int legs = b.Part(sheep, "sheep"), hooves = b.Part(sheep, "hooves");
    for (int k = 0; k < 4; ++k) {
      const double lx = (k & 1 ? 0.14 : -0.14), ly = (k & 2 ? 0.07 : -0.07);
      b.Add(legs, Shape::kCylinder, spot.At(lx, ly, 0.12), {0.028, 0.028, 0.08}, R, wool2, wool,
            Pattern::kNoise, 20.0);
      b.Add(hooves, Shape::kCylinder, spot.At(lx, ly, 0.025), {0.034, 0.034, 0.025}, R, dark, dark,
            Pattern::kNoise, 20.0);
    }
  }

  // Table-top objects at random, non-overlapping spots.
  std::vector<std::pair<Vector3d, double>> taken;  // (centre, radius)
  auto place = [&](double radius) {
    for (int attempt = 0; attempt < 500; ++attempt) {
      const Vector3d c(b.Uniform(-tx + radius + 0.03, tx - radius - 0.03),
                       b.Uniform(-ty + radius + 0.03, ty - radius - 0.03), top_z);
      bool free = true;
      for (const auto& [o, r] : taken) free &= (c - o).head<2>().norm() > r + radius + 0.03;
      if (free) {
        taken.push_back({c, radius});
        return Spot{c, RotZ(b.Uniform(0, 2 * kPi))};
      }
    }
    throw Error("synthetic scene",
                "could not place the table-top objects (seed " + std::to_string(seed) + ")");
  };
  {
    const int bear = b.Object("stuffed bear");
    const Spot sp = place(0.13);
    const Vector3f fur = b.Jitter({0.55f, 0.36f, 0.20f}), fur2 = b.Jitter({0.42f, 0.26f, 0.14f});
    const int body = b.Part(bear, "stuffed bear"), head = b.Part(bear, "stuffed bear");
    const int nose = b.Part(bear, "bear nose");
    b.Add(body, Shape::kEllipsoid, sp.At(0, 0, 0.11), {0.10, 0.09, 0.11}, sp.R, fur, fur2,
          Pattern::kNoise, 30.0);
    b.Add(head, Shape::kEllipsoid, sp.At(0, 0, 0.27), {0.075, 0.075, 0.07}, sp.R, fur, fur2,
          Pattern::kNoise, 30.0);
    b.Add(head, Shape::kEllipsoid, sp.At(0, 0.06, 0.33), {0.025, 0.02, 0.025}, sp.R, fur2, fur,
          Pattern::kNoise, 30.0);
    b.Add(head, Shape::kEllipsoid, sp.At(0, -0.06, 0.33), {0.025, 0.02, 0.025}, sp.R, fur2, fur,
          Pattern::kNoise, 30.0);
    b.Add(nose, Shape::kEllipsoid, sp.At(0.07, 0, 0.26), {0.03, 0.03, 0.025}, sp.R,
          b.Jitter({0.12f, 0.08f, 0.06f}, 0.02f), {0.2f, 0.14f, 0.1f}, Pattern::kNoise, 30.0);
  }
  {
    const int elephant = b.Object("toy elephant");
    const Spot sp = place(0.14);
    const Vector3f grey = b.Jitter({0.55f, 0.58f, 0.65f}), grey2 = b.Jitter({0.45f, 0.48f, 0.55f});
    b.Add(b.Part(elephant, "toy elephant"), Shape::kEllipsoid, sp.At(0, 0, 0.12),
          {0.12, 0.08, 0.075}, sp.R, grey, grey2, Pattern::kNoise, 25.0);
    const int head = b.Part(elephant, "toy elephant");
    b.Add(head, Shape::kEllipsoid, sp.At(0.12, 0, 0.17), {0.06, 0.06, 0.06}, sp.R, grey, grey2,
          Pattern::kNoise, 25.0);
    b.Add(head, Shape::kCylinder, sp.At(0.18, 0, 0.10), {0.018, 0.018, 0.06},
          sp.R * Eigen::AngleAxisd(0.4, Vector3d::UnitY()).toRotationMatrix(), grey2, grey,
          Pattern::kNoise, 25.0);
    const int legs = b.Part(elephant, "toy elephant");
    for (int k = 0; k < 4; ++k)
      b.Add(legs, Shape::kCylinder, sp.At(k & 1 ? 0.07 : -0.07, k & 2 ? 0.04 : -0.04, 0.03),
            {0.025, 0.025, 0.03}, sp.R, grey2, grey, Pattern::kNoise, 25.0);
  }
  {
    const int mug = b.Object("coffee mug");
    const Spot sp = place(0.09);
    const Vector3f glaze = b.Jitter({0.15f, 0.30f, 0.60f}),
                   glaze2 = b.Jitter({0.90f, 0.90f, 0.88f});
    const int body = b.Part(mug, "coffee mug");
    b.Add(body, Shape::kCylinder, sp.At(0, 0, 0.07), {0.06, 0.06, 0.07}, sp.R, glaze, glaze2,
          Pattern::kStripes, 18.0);
    b.Add(b.Part(mug, "coffee mug"), Shape::kBox, sp.At(0.075, 0, 0.075), {0.02, 0.012, 0.045},
          sp.R, glaze, glaze, Pattern::kNoise, 10.0);
    if (b.detail())  // a printed paper label around the mug (no random draws: layouts stay put)
      b.Add(body, Shape::kCylinder, sp.At(0, 0, 0.07), {0.0606, 0.0606, 0.035}, sp.R,
            {0.93f, 0.91f, 0.84f}, {0.08f, 0.08f, 0.12f}, Pattern::kPrintedLabel, 60.0);
  }
  {
    // A plate with the red apple on it: the apple hides part of the plate.
    const int plate = b.Object("plate");
    const Spot sp = place(0.15);
    b.Add(b.Part(plate, "plate"), Shape::kCylinder, sp.At(0, 0, 0.01), {0.15, 0.15, 0.01}, sp.R,
          b.Jitter({0.92f, 0.92f, 0.95f}, 0.03f), b.Jitter({0.75f, 0.78f, 0.85f}, 0.03f),
          Pattern::kNoise, 15.0);
    const int apple = b.Object("red apple");
    b.Add(b.Part(apple, "red apple"), Shape::kEllipsoid, sp.At(0.03, 0.02, 0.07),
          {0.05, 0.05, 0.048}, sp.R, b.Jitter({0.78f, 0.10f, 0.10f}, 0.04f),
          b.Jitter({0.55f, 0.06f, 0.08f}, 0.04f), Pattern::kNoise, 40.0);
  }
  {
    const int apple = b.Object("green apple");
    const Spot sp = place(0.06);
    b.Add(b.Part(apple, "green apple"), Shape::kEllipsoid, sp.At(0, 0, 0.048), {0.05, 0.05, 0.048},
          sp.R, b.Jitter({0.45f, 0.75f, 0.20f}, 0.04f), b.Jitter({0.30f, 0.55f, 0.12f}, 0.04f),
          Pattern::kNoise, 40.0);
  }
  {
    const int cube = b.Object("rubics cube");
    const Spot sp = place(0.08);
    b.Add(b.Part(cube, "rubics cube"), Shape::kBox, sp.At(0, 0, 0.05), {0.05, 0.05, 0.05}, sp.R,
          b.Jitter({0.95f, 0.80f, 0.10f}, 0.03f), b.Jitter({0.10f, 0.35f, 0.80f}, 0.03f),
          Pattern::kChecker, 30.0);
  }
  {
    const int pumpkin = b.Object("pumpkin");
    const Spot sp = place(0.11);
    b.Add(b.Part(pumpkin, "pumpkin"), Shape::kEllipsoid, sp.At(0, 0, 0.07), {0.10, 0.10, 0.07},
          sp.R, b.Jitter({0.95f, 0.50f, 0.08f}, 0.03f), b.Jitter({0.75f, 0.35f, 0.05f}, 0.03f),
          Pattern::kStripes, 25.0);
  }

  // Cameras on an arc facing the room corner, looking at the table; test views interleave with
  // the training views (held out, as LERF-OVS evaluates on frames between training frames).
  const int total = preset.train_views + preset.test_views;
  const double fov_x = 60.0 * kPi / 180.0;
  Camera camera;
  camera.width = preset.width;
  camera.height = preset.height;
  camera.fx = camera.fy = 0.5 * preset.width / std::tan(0.5 * fov_x);
  camera.cx = 0.5 * preset.width;
  camera.cy = 0.5 * preset.height;
  const Vector3d target(0, 0, 0.42);
  const int test_stride = preset.test_views > 0 ? total / preset.test_views : total + 1;
  int tests_made = 0;
  for (int v = 0; v < total; ++v) {
    const double u = (v + 0.5) / total;
    const double azimuth = (-15.0 + 125.0 * u + b.Uniform(-2.0, 2.0)) * kPi / 180.0;
    const double elevation =
        (18.0 + 34.0 * (0.5 + 0.5 * std::sin(7.0 * kPi * u)) + b.Uniform(-3, 3)) * kPi / 180.0;
    const double radius = b.Uniform(1.7, 2.1);
    const Vector3d eye =
        target + radius * Vector3d(std::cos(azimuth) * std::cos(elevation),
                                   std::sin(azimuth) * std::cos(elevation), std::sin(elevation));
    CameraView view;
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%05d", v + 1);
    view.name = name;
    view.camera = camera;
    view.pose =
        Pose::LookAt(eye, target + Vector3d(b.Uniform(-0.05, 0.05), b.Uniform(-0.05, 0.05), 0),
                     Vector3d::UnitZ());
    view.test = tests_made < preset.test_views && v % test_stride == test_stride / 2;
    tests_made += view.test;
    s.views.push_back(view);
  }
  return s;
}

}  // namespace sg::synthetic
