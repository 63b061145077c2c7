#pragma once
// Linked cells plus a Verlet list with a skin. The list is a half list in CSR form: for owned
// particle i, neighbours j > i (owned or ghost). Contact history is stored beside the list
// (history_size doubles per pair) and carried across rebuilds and re-sorts.
#include <cstdint>
#include <iosfwd>
#include <vector>

#include "dem/particles.h"
#include "dem/soa_array.h"
#include "dem/vec3.h"

namespace dem {

// Uniform grid of cubic cells over the bounding box of all particles.
class CellGrid {
 public:
  // Bins particles [0, p.size()) into cells of edge >= min_cell_size.
  void build(const ParticleData& p, double min_cell_size);
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nz() const { return nz_; }
  double cell_size() const { return h_; }
  Vec3 origin() const { return lo_; }
  // Cell of a point (clamped to the grid).
  std::uint32_t cell_of(double x, double y, double z) const;
  std::uint32_t cell_index(int ix, int iy, int iz) const {
    return static_cast<std::uint32_t>((iz * ny_ + iy) * nx_ + ix);
  }
  void cell_coords(std::uint32_t c, int& ix, int& iy, int& iz) const {
    ix = static_cast<int>(c % nx_);
    iy = static_cast<int>((c / nx_) % ny_);
    iz = static_cast<int>(c / (static_cast<std::uint32_t>(nx_) * ny_));
  }
  // Particles of cell c: items()[start()[c] .. start()[c+1]).
  const std::vector<std::uint32_t>& start() const { return start_; }
  const std::vector<std::uint32_t>& items() const { return items_; }

 private:
  Vec3 lo_;
  double h_ = 1.0;
  int nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::uint32_t> start_, items_;
};

class NeighborList {
 public:
  NeighborList(double skin, int history_size);

  double skin() const { return skin_; }
  int history_size() const { return hsize_; }

  // True if some particle moved more than half the skin (minus extra_displacement, the largest
  // wall motion since the last build) since the last build.
  bool needs_rebuild(const ParticleData& p, double extra_displacement = 0.0) const;
  // The same test for a largest squared particle displacement computed by the caller
  // (the integrator computes it while drifting).
  bool needs_rebuild(double max_displacement2, std::size_t n_owned,
                     double extra_displacement) const;
  // Positions at the last build (owned range).
  const double* x_at_build() const { return x0_.data(); }
  const double* y_at_build() const { return y0_.data(); }
  const double* z_at_build() const { return z0_.data(); }
  bool has_reference(std::size_t n_owned) const { return n_builds_ > 0 && x0_.size() == n_owned; }

  // Order of owned particles by cell (new index k holds old particle order[k]).
  std::vector<std::uint32_t> sort_order(const ParticleData& p) const;

  // Rebuilds the list. If the owned particles were permuted since the previous build,
  // new_to_old gives the permutation so that history follows the particles. Without
  // carry_history the history starts at zero (a distributed build fills it by particle id).
  void build(const ParticleData& p, const std::vector<std::uint32_t>* new_to_old = nullptr,
             bool carry_history = true);

  std::size_t n_pairs() const { return neighbors_.size(); }
  std::size_t n_builds() const { return n_builds_; }
  // Longest neighbour list of one particle at the last build.
  std::size_t max_neighbors() const { return max_neighbors_; }
  const std::vector<std::uint32_t>& offsets() const { return offsets_; }
  const std::vector<std::uint32_t>& neighbors() const { return neighbors_; }
  std::vector<double>& history() { return history_; }
  // 1 where the pair was in contact at the last force computation (history is live).
  std::vector<std::uint8_t>& touching() { return touching_; }
  const std::vector<std::uint8_t>& touching() const { return touching_; }
  const std::vector<double>& history() const { return history_; }
  const CellGrid& grid() const { return grid_; }
  // Largest particle radius at the last build.
  double max_radius() const { return r_max_; }

  // Binary state for checkpoints: the list, its history and the reference positions, so
  // that a restarted run rebuilds at the same steps as an uninterrupted one.
  void save(std::ostream& out) const;
  void load(std::istream& in);

 private:
  double skin_;
  int hsize_;
  CellGrid grid_;
  std::vector<std::uint32_t> offsets_, neighbors_;
  std::vector<double> history_;
  std::vector<std::uint8_t> touching_;
  SoaArray<double> x0_{22}, y0_{23}, z0_{24};  // positions at the last build
  double r_max_ = 0.0;
  std::size_t n_builds_ = 0;
  std::size_t max_neighbors_ = 0;
};

}  // namespace dem
