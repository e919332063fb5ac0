#include "core/synthetic/primitives.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace sg::synthetic {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Entry and exit of the slab |x| <= h along one axis; false when the ray misses it.
bool Slab(double o, double d, double h, double* enter, double* exit) {
  if (std::abs(d) < 1e-12) {
    if (std::abs(o) > h) return false;
    *enter = -kInf;
    *exit = kInf;
    return true;
  }
  double a = (-h - o) / d, b = (h - o) / d;
  if (a > b) std::swap(a, b);
  *enter = a;
  *exit = b;
  return true;
}

double Hash(int64_t x, int64_t y, int64_t z) {
  uint64_t h = static_cast<uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
               static_cast<uint64_t>(y) * 0xC2B2AE3D27D4EB4FULL ^
               static_cast<uint64_t>(z) * 0x165667B19E3779F9ULL;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 29;
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

// Smooth value noise in [0, 1].
double ValueNoise(const Eigen::Vector3d& p) {
  const Eigen::Vector3d f = p.array().floor();
  const Eigen::Vector3d u = p - f;
  const Eigen::Vector3d s = u.array() * u.array() * (3.0 - 2.0 * u.array());
  const auto x = static_cast<int64_t>(f.x()), y = static_cast<int64_t>(f.y()),
             z = static_cast<int64_t>(f.z());
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    const double w = (dx ? s.x() : 1 - s.x()) * (dy ? s.y() : 1 - s.y()) * (dz ? s.z() : 1 - s.z());
    v += w * Hash(x + dx, y + dy, z + dz);
  }
  return v;
}

double Fract(double v) { return v - std::floor(v); }

double WoodGrain(const Eigen::Vector3d& p) {
  const double bend = 1.6 * ValueNoise(Eigen::Vector3d(0.15 * p.x(), 0.8 * p.y(), 0.8 * p.z()));
  const double ring = Fract(std::hypot(p.y() + 3.7, p.z() + 9.1) + bend);
  const double fibre = ValueNoise(Eigen::Vector3d(0.4 * p.x(), 9.0 * p.y(), 9.0 * p.z()));
  return 0.6 * std::pow(ring, 4) + 0.4 * fibre;
}

double Cloth(const Eigen::Vector3d& p) {
  const auto band = [](double v) {
    return static_cast<double>(static_cast<int64_t>(std::floor(v / 4)) & 1);
  };
  const double plaid = 0.5 * (band(p.x()) + band(p.y()));
  // Over-under weave: in alternate thread cells the warp or the weft is on top.
  const bool warp_on_top = (static_cast<int64_t>(std::floor(p.x()) + std::floor(p.y())) & 1) != 0;
  const double thread = warp_on_top ? std::pow(std::sin(3.141592653589793 * p.x()), 2)
                                    : std::pow(std::sin(3.141592653589793 * p.y()), 2);
  return 0.75 * plaid + 0.25 * thread;
}

// Glyph cells of 3x5 strokes in text rows with line gaps; u runs along a row, v across rows.
double PrintedLabel(double u, double v) {
  const auto row = static_cast<int64_t>(std::floor(v / 1.6));
  const double in_row = Fract(v / 1.6) * 1.6;
  if (in_row > 1.0) return 0.0;  // line spacing
  const auto cell = static_cast<int64_t>(std::floor(u));
  if (Hash(cell, row, 17) < 0.18) return 0.0;  // word gaps
  const auto sx = static_cast<int64_t>(Fract(u) * 3.6), sy = static_cast<int64_t>(in_row * 5);
  if (sx >= 3) return 0.0;  // letter spacing
  return Hash(cell * 3 + sx, row * 5 + sy, 29) < 0.55 ? 1.0 : 0.0;
}

}  // namespace

bool Primitive::Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                          double* t, Eigen::Vector3d* normal) const {
  // Cheap rejection against the bounding sphere first.
  const Eigen::Vector3d oc = origin - center;
  const double b = oc.dot(direction), r = BoundingRadius();
  if (b > 0 && oc.squaredNorm() > r * r) return false;
  if (oc.squaredNorm() - b * b > r * r) return false;

  const Eigen::Vector3d o = rotation.transpose() * oc;
  const Eigen::Vector3d d = rotation.transpose() * direction;
  double enter = -kInf, exit = kInf;
  Eigen::Vector3d n_local;
  switch (shape) {
    case Shape::kEllipsoid: {
      const Eigen::Vector3d os = o.cwiseQuotient(half), ds = d.cwiseQuotient(half);
      const double A = ds.squaredNorm(), B = os.dot(ds), C = os.squaredNorm() - 1;
      const double disc = B * B - A * C;
      if (disc < 0) return false;
      const double q = std::sqrt(disc);
      enter = (-B - q) / A;
      exit = (-B + q) / A;
      n_local = (o + enter * d).cwiseQuotient(half.cwiseProduct(half));
      break;
    }
    case Shape::kBox: {
      int axis = 0;
      for (int k = 0; k < 3; ++k) {
        double a, c;
        if (!Slab(o[k], d[k], half[k], &a, &c)) return false;
        if (a > enter) {
          enter = a;
          axis = k;
        }
        exit = std::min(exit, c);
      }
      n_local = Eigen::Vector3d::Zero();
      n_local[axis] = d[axis] > 0 ? -1 : 1;
      break;
    }
    case Shape::kCylinder: {
      const double rr = half.x();
      const double A = d.x() * d.x() + d.y() * d.y(), B = o.x() * d.x() + o.y() * d.y(),
                   C = o.x() * o.x() + o.y() * o.y() - rr * rr;
      double side_in = -kInf, side_out = kInf;
      if (A < 1e-12) {
        if (C > 0) return false;
      } else {
        const double disc = B * B - A * C;
        if (disc < 0) return false;
        const double q = std::sqrt(disc);
        side_in = (-B - q) / A;
        side_out = (-B + q) / A;
      }
      double cap_in, cap_out;
      if (!Slab(o.z(), d.z(), half.z(), &cap_in, &cap_out)) return false;
      enter = std::max(side_in, cap_in);
      exit = std::min(side_out, cap_out);
      if (side_in >= cap_in) {
        const Eigen::Vector3d p = o + enter * d;
        n_local = Eigen::Vector3d(p.x(), p.y(), 0);
      } else {
        n_local = Eigen::Vector3d(0, 0, d.z() > 0 ? -1 : 1);
      }
      break;
    }
  }
  if (enter > exit || enter <= 1e-9) return false;  // miss, or origin inside (never the case)
  *t = enter;
  *normal = (rotation * n_local).normalized();
  return true;
}

Eigen::Vector3f Primitive::Albedo(const Eigen::Vector3d& world_point) const {
  const Eigen::Vector3d p = rotation.transpose() * (world_point - center) * pattern_frequency;
  double mix = 0;
  switch (pattern) {
    case Pattern::kNoise:
      mix = 0.65 * ValueNoise(p) + 0.35 * ValueNoise(2.7 * p + Eigen::Vector3d(5.2, 1.3, 7.1));
      break;
    case Pattern::kChecker: {
      const auto sum =
          static_cast<int64_t>(std::floor(p.x()) + std::floor(p.y()) + std::floor(p.z()));
      mix = (sum & 1) ? 1.0 : 0.0;
      break;
    }
    case Pattern::kStripes:
      mix = 0.5 + 0.5 * std::sin(6.283185307179586 * p.x());
      break;
    case Pattern::kWoodGrain:
      mix = WoodGrain(p);
      break;
    case Pattern::kCloth:
      mix = Cloth(p);
      break;
    case Pattern::kPrintedLabel:
      // Around a cylinder's axis (arc length), or across a box's local x-z face.
      mix = shape == Shape::kCylinder
                ? PrintedLabel(std::atan2(p.y(), p.x()) * half.x() * pattern_frequency, p.z())
                : PrintedLabel(p.x(), p.z());
      break;
  }
  const Eigen::Vector3f albedo = color_a + static_cast<float>(mix) * (color_b - color_a);
  if (fine_detail <= 0) return albedo;
  const double grain = ValueNoise(7.3 * p + Eigen::Vector3d(2.9, 8.3, 4.4)) - 0.5;
  return (albedo * static_cast<float>(1.0 + fine_detail * grain)).cwiseMin(1.0f);
}

}  // namespace sg::synthetic
