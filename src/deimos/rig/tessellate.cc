#include "deimos/rig/tessellate.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace deimos::rig {

namespace {

// A box face; its texture coordinates are the corners' in-plane coordinates (u, v axes), in metres.
void Quad(ImportedMesh& m, const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
          const Eigen::Vector3f& d, const Eigen::Vector3f& n, int u, int v) {
  const auto base = static_cast<std::uint32_t>(m.positions.size());
  for (const auto& p : {a, b, c, d}) {
    m.positions.push_back(p);
    m.normals.push_back(n);
    m.uvs.emplace_back(p(u), p(v));
  }
  for (std::uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + i);
}

}  // namespace

ImportedMesh Tessellate(const model::Geometry& g, int segments) {
  ImportedMesh m;
  const float pi = std::numbers::pi_v<float>;
  switch (g.type) {
    case model::GeometryType::kBox: {
      const Eigen::Vector3f h = (0.5 * g.box_size).cast<float>();
      for (int axis = 0; axis < 3; ++axis) {
        for (float sign : {-1.0f, 1.0f}) {
          const int u = (axis + 1) % 3, v = (axis + 2) % 3;
          Eigen::Vector3f n = Eigen::Vector3f::Zero();
          n(axis) = sign;
          auto corner = [&](float su, float sv) {
            Eigen::Vector3f p;
            p(axis) = sign * h(axis);
            p(u) = su * h(u);
            p(v) = sv * h(v);
            return p;
          };
          // Counter-clockwise seen from outside: (u, v) is right-handed with the axis for +.
          // Every face is textured along its longer side (wood grain along a board).
          const bool wide = h(u) >= h(v);
          if (sign > 0) {
            Quad(m, corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1), n, wide ? u : v, wide ? v : u);
          } else {
            Quad(m, corner(-1, -1), corner(-1, 1), corner(1, 1), corner(1, -1), n, wide ? u : v, wide ? v : u);
          }
        }
      }
      break;
    }
    case model::GeometryType::kCylinder: {
      const float r = static_cast<float>(g.radius), h = static_cast<float>(g.length / 2);
      for (int i = 0; i < segments; ++i) {
        const float a0 = 2 * pi * i / segments, a1 = 2 * pi * (i + 1) / segments;
        const Eigen::Vector3f n0(std::cos(a0), std::sin(a0), 0), n1(std::cos(a1), std::sin(a1), 0);
        const auto base = static_cast<std::uint32_t>(m.positions.size());
        for (const auto& [p, n] : {std::pair{Eigen::Vector3f(r * n0.x(), r * n0.y(), -h), n0},
                                   std::pair{Eigen::Vector3f(r * n1.x(), r * n1.y(), -h), n1},
                                   std::pair{Eigen::Vector3f(r * n1.x(), r * n1.y(), h), n1},
                                   std::pair{Eigen::Vector3f(r * n0.x(), r * n0.y(), h), n0}}) {
          m.positions.push_back(p);
          m.normals.push_back(n);
          m.uvs.emplace_back(r * (n == n0 ? a0 : a1), p.z());  // the side unrolled
        }
        for (std::uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) m.indices.push_back(base + k);
        // Caps: a fan triangle each.
        for (float sign : {-1.0f, 1.0f}) {
          const auto c = static_cast<std::uint32_t>(m.positions.size());
          const Eigen::Vector3f n(0, 0, sign);
          m.positions.emplace_back(0, 0, sign * h);
          m.positions.emplace_back(r * n0.x(), r * n0.y(), sign * h);
          m.positions.emplace_back(r * n1.x(), r * n1.y(), sign * h);
          for (int k = 0; k < 3; ++k) {
            m.normals.push_back(n);
            m.uvs.emplace_back(m.positions[c + k].x(), m.positions[c + k].y());  // the cap from above
          }
          if (sign > 0) {
            for (std::uint32_t k : {0u, 1u, 2u}) m.indices.push_back(c + k);
          } else {
            for (std::uint32_t k : {0u, 2u, 1u}) m.indices.push_back(c + k);
          }
        }
      }
      break;
    }
    case model::GeometryType::kSphere: {
      const float r = static_cast<float>(g.radius);
      const int rings = std::max(4, segments / 2);
      for (int i = 0; i <= rings; ++i) {
        const float theta = pi * i / rings;
        for (int j = 0; j <= segments; ++j) {
          const float phi = 2 * pi * j / segments;
          const Eigen::Vector3f n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
          m.positions.push_back(r * n);
          m.normals.push_back(n);
          m.uvs.emplace_back(r * phi, r * (pi - theta));  // longitude and latitude, as arc lengths
        }
      }
      const int row = segments + 1;
      for (int i = 0; i < rings; ++i) {
        for (int j = 0; j < segments; ++j) {
          const auto a = static_cast<std::uint32_t>(i * row + j), b = a + 1, c = a + row, d = c + 1;
          if (i != 0) {
            for (std::uint32_t k : {a, c, b}) m.indices.push_back(k);
          }
          if (i != rings - 1) {
            for (std::uint32_t k : {b, c, d}) m.indices.push_back(k);
          }
        }
      }
      break;
    }
    case model::GeometryType::kMesh:
      throw std::invalid_argument("Tessellate(): a mesh geometry has no tessellation");
  }
  return m;
}

}  // namespace deimos::rig
