#include "dem/neighbor_list.h"

#include "dem/binary_io.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dem {

void CellGrid::build(const ParticleData& p, double min_cell_size) {
  const std::size_t n = p.size();
  Vec3 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
          std::numeric_limits<double>::max()};
  Vec3 hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    lo.x = std::min(lo.x, p.x[i]); hi.x = std::max(hi.x, p.x[i]);
    lo.y = std::min(lo.y, p.y[i]); hi.y = std::max(hi.y, p.y[i]);
    lo.z = std::min(lo.z, p.z[i]); hi.z = std::max(hi.z, p.z[i]);
  }
  if (n == 0) lo = hi = Vec3{};
  h_ = min_cell_size;
  // Keep the grid no larger than a few cells per particle when particles are spread out.
  const double max_cells = 8.0 * static_cast<double>(std::max<std::size_t>(n, 1)) + 27.0;
  for (;;) {
    const double cx = std::floor((hi.x - lo.x) / h_) + 1.0;
    const double cy = std::floor((hi.y - lo.y) / h_) + 1.0;
    const double cz = std::floor((hi.z - lo.z) / h_) + 1.0;
    if (cx * cy * cz <= max_cells) {
      nx_ = static_cast<int>(cx); ny_ = static_cast<int>(cy); nz_ = static_cast<int>(cz);
      break;
    }
    h_ *= 1.26;
  }
  lo_ = lo;
  const std::size_t nc = static_cast<std::size_t>(nx_) * ny_ * nz_;
  start_.assign(nc + 1, 0);
  std::vector<std::uint32_t> cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = cell_of(p.x[i], p.y[i], p.z[i]);
    ++start_[cell[i] + 1];
  }
  for (std::size_t c = 0; c < nc; ++c) start_[c + 1] += start_[c];
  items_.resize(n);
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) items_[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
}

std::uint32_t CellGrid::cell_of(double x, double y, double z) const {
  const int ix = std::clamp(static_cast<int>((x - lo_.x) / h_), 0, nx_ - 1);
  const int iy = std::clamp(static_cast<int>((y - lo_.y) / h_), 0, ny_ - 1);
  const int iz = std::clamp(static_cast<int>((z - lo_.z) / h_), 0, nz_ - 1);
  return cell_index(ix, iy, iz);
}

NeighborList::NeighborList(double skin, int history_size) : skin_(skin), hsize_(history_size) {
  if (!(skin > 0.0)) throw std::invalid_argument("neighbour skin must be positive");
}

bool NeighborList::needs_rebuild(const ParticleData& p, double extra_displacement) const {
  if (x0_.size() != p.n_owned() || n_builds_ == 0) return true;
  const double lim = 0.5 * skin_ - extra_displacement;
  if (lim <= 0.0) return true;
  const double lim2 = lim * lim;
  const std::size_t n = p.n_owned();  // owned range
  double dmax2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = p.x[i] - x0_[i], dy = p.y[i] - y0_[i], dz = p.z[i] - z0_[i];
    dmax2 = std::max(dmax2, dx * dx + dy * dy + dz * dz);
  }
  return dmax2 > lim2;
}

bool NeighborList::needs_rebuild(double max_displacement2, std::size_t n_owned,
                                 double extra_displacement) const {
  if (!has_reference(n_owned)) return true;
  const double lim = 0.5 * skin_ - extra_displacement;
  return lim <= 0.0 || max_displacement2 > lim * lim;
}

std::vector<std::uint32_t> NeighborList::sort_order(const ParticleData& p) const {
  double r_max = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) r_max = std::max(r_max, p.radius[i]);
  CellGrid g;
  g.build(p, 2.0 * r_max + skin_);
  std::vector<std::uint32_t> order;
  order.reserve(p.n_owned());
  for (std::uint32_t k : g.items())
    if (k < p.n_owned()) order.push_back(k);  // owned range only; ghosts keep their place
  return order;
}

void NeighborList::build(const ParticleData& p, const std::vector<std::uint32_t>* new_to_old,
                         bool carry_history) {
  const std::size_t n_own = p.n_owned();
  const std::size_t n_all = p.size();
  r_max_ = 0.0;
  for (std::size_t i = 0; i < n_all; ++i) r_max_ = std::max(r_max_, p.radius[i]);
  grid_.build(p, 2.0 * r_max_ + skin_);

  const std::size_t expected = neighbors_.size() + neighbors_.size() / 8 + 16;
  if (!carry_history) {
    // Nothing is read from the old list: release it before the new one is allocated, so
    // that the two are never held together (a distributed build holds the history payload).
    std::vector<std::uint32_t>().swap(offsets_);
    std::vector<std::uint32_t>().swap(neighbors_);
    std::vector<double>().swap(history_);
    std::vector<std::uint8_t>().swap(touching_);
  }
  std::vector<std::uint32_t> offsets(n_own + 1, 0);
  std::vector<std::uint32_t> nbrs;
  nbrs.reserve(expected);
  std::size_t longest = 0;
  const auto& cstart = grid_.start();
  const auto& citems = grid_.items();
  for (std::size_t i = 0; i < n_own; ++i) {  // owned range
    const double xi = p.x[i], yi = p.y[i], zi = p.z[i], ri = p.radius[i] + skin_;
    int cx, cy, cz;
    grid_.cell_coords(grid_.cell_of(xi, yi, zi), cx, cy, cz);
    const std::size_t first = nbrs.size();
    for (int dz = -1; dz <= 1; ++dz) {
      const int kz = cz + dz;
      if (kz < 0 || kz >= grid_.nz()) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int ky = cy + dy;
        if (ky < 0 || ky >= grid_.ny()) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int kx = cx + dx;
          if (kx < 0 || kx >= grid_.nx()) continue;
          const std::uint32_t c = grid_.cell_index(kx, ky, kz);
          for (std::uint32_t k = cstart[c]; k < cstart[c + 1]; ++k) {
            const std::uint32_t j = citems[k];
            if (j <= i) continue;
            const double ddx = xi - p.x[j], ddy = yi - p.y[j], ddz = zi - p.z[j];
            const double cut = ri + p.radius[j];
            if (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut) nbrs.push_back(j);
          }
        }
      }
    }
    std::sort(nbrs.begin() + first, nbrs.end());
    offsets[i + 1] = static_cast<std::uint32_t>(nbrs.size());
    longest = std::max(longest, nbrs.size() - first);
  }

  // Carry history over: a pair (a, b) of new indices was (oa, ob) before. The old half list
  // stores it under min(oa, ob); the stored history is that of the lower index relative to
  // the higher one, so it changes sign when the order flips.
  std::vector<double> hist(nbrs.size() * hsize_, 0.0);
  std::vector<std::uint8_t> touch(nbrs.size(), 0);
  if (carry_history && !history_.empty() && n_builds_ > 0) {
    auto old_index = [&](std::uint32_t k) -> std::uint32_t {
      return (new_to_old && k < n_own) ? (*new_to_old)[k] : k;
    };
    const std::size_t n_old = offsets_.size() - 1;
    for (std::size_t a = 0; a < n_own; ++a) {
      const std::uint32_t oa = old_index(static_cast<std::uint32_t>(a));
      for (std::uint32_t k = offsets[a]; k < offsets[a + 1]; ++k) {
        const std::uint32_t ob = old_index(nbrs[k]);
        const std::uint32_t lo = std::min(oa, ob), hi = std::max(oa, ob);
        if (lo >= n_old) continue;
        const auto beg = neighbors_.begin() + offsets_[lo];
        const auto end = neighbors_.begin() + offsets_[lo + 1];
        const auto it = std::lower_bound(beg, end, hi);
        if (it == end || *it != hi) continue;
        const double* src = &history_[static_cast<std::size_t>(it - neighbors_.begin()) * hsize_];
        const double sign = (oa < ob) ? 1.0 : -1.0;
        for (int h = 0; h < hsize_; ++h) hist[k * hsize_ + h] = sign * src[h];
        touch[k] = touching_[static_cast<std::size_t>(it - neighbors_.begin())];
      }
    }
  }
  offsets_ = std::move(offsets);
  neighbors_ = std::move(nbrs);
  history_ = std::move(hist);
  touching_ = std::move(touch);
  max_neighbors_ = longest;

  x0_.assign(p.x.begin(), p.x.begin() + n_own);
  y0_.assign(p.y.begin(), p.y.begin() + n_own);
  z0_.assign(p.z.begin(), p.z.begin() + n_own);
  ++n_builds_;
}

void NeighborList::save(std::ostream& out) const {
  bin::put(out, skin_);
  bin::put(out, hsize_);
  bin::put(out, r_max_);
  bin::put(out, static_cast<std::uint64_t>(n_builds_));
  bin::put(out, static_cast<std::uint64_t>(max_neighbors_));
  bin::put_array(out, offsets_);
  bin::put_array(out, neighbors_);
  bin::put_array(out, history_);
  bin::put_array(out, touching_);
  bin::put_array(out, x0_);
  bin::put_array(out, y0_);
  bin::put_array(out, z0_);
}

void NeighborList::load(std::istream& in) {
  double skin = 0;
  int hsize = 0;
  bin::get(in, skin);
  bin::get(in, hsize);
  if (skin != skin_ || hsize != hsize_)
    throw InputError("checkpoint: neighbour skin or contact model differs from this run");
  std::uint64_t nb = 0, mn = 0;
  bin::get(in, r_max_);
  bin::get(in, nb);
  bin::get(in, mn);
  n_builds_ = static_cast<std::size_t>(nb);
  max_neighbors_ = static_cast<std::size_t>(mn);
  bin::get_array(in, offsets_);
  bin::get_array(in, neighbors_);
  bin::get_array(in, history_);
  bin::get_array(in, touching_);
  bin::get_array(in, x0_);
  bin::get_array(in, y0_);
  bin::get_array(in, z0_);
}

}  // namespace dem
