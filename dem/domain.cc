#include "dem/domain.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace dem {

double DomainBox::distance2(const Vec3& x) const {
  auto gap = [](double v, double lo, double hi) {
    return v < lo ? lo - v : (v > hi ? v - hi : 0.0);
  };
  const double dx = gap(x.x, lo.x, hi.x), dy = gap(x.y, lo.y, hi.y), dz = gap(x.z, lo.z, hi.z);
  return dx * dx + dy * dy + dz * dz;
}

namespace {

double& coord(Vec3& v, int axis) { return axis == 0 ? v.x : (axis == 1 ? v.y : v.z); }
double coord(const Vec3& v, int axis) { return axis == 0 ? v.x : (axis == 1 ? v.y : v.z); }

// Cuts `box` (holding the points idx[first, last)) into parts boxes, appended to out in
// order.
void bisect(const std::vector<Vec3>& pts, std::vector<std::uint32_t>& idx, std::size_t first,
            std::size_t last, const DomainBox& box, int parts, std::vector<DomainBox>& out) {
  if (parts == 1) {
    out.push_back(box);
    return;
  }
  const int left_parts = parts / 2;
  const std::size_t n = last - first;
  // The longest extent of the points (of the box when it holds none).
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t k = first; k < last; ++k)
    for (int a = 0; a < 3; ++a) {
      coord(lo, a) = std::min(coord(lo, a), coord(pts[idx[k]], a));
      coord(hi, a) = std::max(coord(hi, a), coord(pts[idx[k]], a));
    }
  int axis = 0;
  double cut = 0.0;
  if (n >= 2) {
    for (int a = 1; a < 3; ++a)
      if (coord(hi, a) - coord(lo, a) > coord(hi, axis) - coord(lo, axis)) axis = a;
    // The left part takes round(n * left_parts / parts) points; the cut lies half way
    // between the last of them and the next (ties in rank of the index keep it determinate).
    std::size_t k = (n * static_cast<std::size_t>(left_parts) + parts / 2) / parts;
    k = std::clamp<std::size_t>(k, 1, n - 1);
    auto less = [&](std::uint32_t a, std::uint32_t b) {
      const double ca = coord(pts[a], axis), cb = coord(pts[b], axis);
      return ca < cb || (ca == cb && a < b);
    };
    std::sort(idx.begin() + first, idx.begin() + last, less);
    const double below = coord(pts[idx[first + k - 1]], axis), above = coord(pts[idx[first + k]], axis);
    cut = 0.5 * (below + above);
    // Points equal to the cut belong to the upper box ([lo, hi)); move the cut if needed.
    std::size_t m = first;
    while (m < last && coord(pts[idx[m]], axis) < cut) ++m;
    DomainBox lower = box, upper = box;
    coord(lower.hi, axis) = cut;
    coord(upper.lo, axis) = cut;
    bisect(pts, idx, first, m, lower, left_parts, out);
    bisect(pts, idx, m, last, upper, parts - left_parts, out);
    return;
  }
  // Fewer than two points: cut the box (or, unbounded, the points' position) in the middle
  // of its longest finite extent along x.
  const double a = std::isfinite(box.lo.x) ? box.lo.x : (n ? coord(pts[idx[first]], 0) - 1.0 : -1.0);
  const double b = std::isfinite(box.hi.x) ? box.hi.x : (n ? coord(pts[idx[first]], 0) + 1.0 : 1.0);
  cut = 0.5 * (a + b);
  DomainBox lower = box, upper = box;
  lower.hi.x = cut;
  upper.lo.x = cut;
  std::size_t m = first;
  if (n == 1 && pts[idx[first]].x < cut) m = last;
  bisect(pts, idx, first, m, lower, left_parts, out);
  bisect(pts, idx, m, last, upper, parts - left_parts, out);
}

}  // namespace

std::vector<DomainBox> recursive_bisection(const std::vector<Vec3>& points, int parts) {
  if (parts < 1) throw std::invalid_argument("recursive_bisection: parts must be at least 1");
  std::vector<std::uint32_t> idx(points.size());
  std::iota(idx.begin(), idx.end(), 0u);
  std::vector<DomainBox> out;
  out.reserve(static_cast<std::size_t>(parts));
  bisect(points, idx, 0, idx.size(), DomainBox{}, parts, out);
  return out;
}

}  // namespace dem
