#pragma once
// Sphere state as a structure of arrays. Owned particles occupy [0, n_owned), ghost copies
// (from neighbouring ranks, when distributed) follow in [n_owned, size()). A single-rank
// run has no ghosts.
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <vector>

#include "dem/soa_array.h"
#include "dem/vec3.h"

namespace dem {

class ParticleData {
 public:
  // Positions, velocities, angular velocities, forces and torques, one array per component.
  // Each array has its own slot (page offset), see soa_array.h.
  SoaArray<double> x{0}, y{1}, z{2};
  SoaArray<double> vx{3}, vy{4}, vz{5};
  SoaArray<double> wx{6}, wy{7}, wz{8};
  SoaArray<double> fx{9}, fy{10}, fz{11};
  SoaArray<double> tx{12}, ty{13}, tz{14};
  SoaArray<double> radius{15}, mass{16}, inv_mass{17}, inv_inertia{18};
  SoaArray<int> material{19};
  SoaArray<std::int64_t> id{20};
  // 1 when the particle is frozen (moves only with a prescribed velocity, e.g. glued balls).
  SoaArray<std::uint8_t> fixed{21};

  std::size_t size() const { return x.size(); }
  std::size_t n_owned() const { return n_owned_; }
  std::size_t n_ghost() const { return size() - n_owned_; }

  // Appends an owned particle (before any ghosts exist); density in kg/m3. Returns its index.
  std::size_t add(std::int64_t pid, const Vec3& pos, double r, double density, int mat,
                  const Vec3& vel = {}, const Vec3& omega = {});
  void reserve(std::size_t n);
  void clear();

  Vec3 position(std::size_t i) const { return {x[i], y[i], z[i]}; }
  Vec3 velocity(std::size_t i) const { return {vx[i], vy[i], vz[i]}; }
  Vec3 omega(std::size_t i) const { return {wx[i], wy[i], wz[i]}; }
  Vec3 force(std::size_t i) const { return {fx[i], fy[i], fz[i]}; }
  Vec3 torque(std::size_t i) const { return {tx[i], ty[i], tz[i]}; }
  void set_position(std::size_t i, const Vec3& p) { x[i] = p.x; y[i] = p.y; z[i] = p.z; }
  void set_velocity(std::size_t i, const Vec3& v) { vx[i] = v.x; vy[i] = v.y; vz[i] = v.z; }
  void set_omega(std::size_t i, const Vec3& w) { wx[i] = w.x; wy[i] = w.y; wz[i] = w.z; }

  // Reorders owned particles: new index k holds old particle new_to_old[k].
  void permute(const std::vector<std::uint32_t>& new_to_old);

  // Zeroes forces and torques on [0, size()).
  void zero_forces();

  // Total translational + rotational kinetic energy of owned particles (J).
  double kinetic_energy() const;
  double total_mass() const;

  // Distributed runs (dem/domain.h). One particle's state as kPackedValues doubles (the
  // id, material and fixed tag as exact small integers).
  static constexpr std::size_t kPackedValues = 22;
  void pack(std::size_t i, double* out) const;
  // Appends a particle written by pack(): an owned one (only while there are no ghosts) or
  // a ghost. Returns its index.
  std::size_t append_packed(const double* in, bool ghost);
  // Keeps the owned particles with keep[i] != 0, in their order; ghosts are dropped.
  void keep_owned(const std::vector<std::uint8_t>& keep);
  // Releases the arrays' spare capacity beyond `capacity` entries (or the current count,
  // if larger): after a rank kept its share of a whole specimen.
  void fit_capacity(std::size_t capacity);
  // Removes the ghosts.
  void drop_ghosts();

  // Binary state for checkpoints (all arrays, owned count).
  void save(std::ostream& out) const;
  void load(std::istream& in);

 private:
  std::size_t n_owned_ = 0;
};

}  // namespace dem
