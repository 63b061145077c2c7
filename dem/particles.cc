#include "dem/particles.h"
#include "dem/constants.h"

#include "dem/binary_io.h"

#include <cmath>
#include <stdexcept>
#include <type_traits>

namespace dem {

namespace {

template <typename T>
void permute_array(SoaArray<T>& a, const std::vector<std::uint32_t>& new_to_old,
                   std::vector<T>& scratch) {
  scratch.resize(new_to_old.size());
  for (std::size_t k = 0; k < new_to_old.size(); ++k) scratch[k] = a[new_to_old[k]];
  std::copy(scratch.begin(), scratch.end(), a.begin());
}

// Calls f on every per-particle array of p, in the one order that checkpoints, packed states
// and permutations use: the nineteen double arrays, then material, id and fixed.
template <typename P, typename F>
void each_array(P& p, F&& f) {
  for (auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz,
                  &p.tx, &p.ty, &p.tz, &p.radius, &p.mass, &p.inv_mass, &p.inv_inertia})
    f(*a);
  f(p.material);
  f(p.id);
  f(p.fixed);
}
}  // namespace

std::size_t ParticleData::add(std::int64_t pid, const Vec3& pos, double r, double density,
                              int mat, const Vec3& vel, const Vec3& w) {
  if (!(r > 0.0)) throw std::invalid_argument("particle radius must be positive");
  if (!(density > 0.0)) throw std::invalid_argument("particle density must be positive");
  if (n_ghost() != 0) throw std::logic_error("ParticleData::add after ghosts were created");
  const double m = density * 4.0 / 3.0 * kPi * r * r * r;  // sphere mass
  const double inertia = 0.4 * m * r * r;                  // I = 2/5 m r^2 (solid sphere)
  x.push_back(pos.x); y.push_back(pos.y); z.push_back(pos.z);
  vx.push_back(vel.x); vy.push_back(vel.y); vz.push_back(vel.z);
  wx.push_back(w.x); wy.push_back(w.y); wz.push_back(w.z);
  fx.push_back(0); fy.push_back(0); fz.push_back(0);
  tx.push_back(0); ty.push_back(0); tz.push_back(0);
  radius.push_back(r);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / inertia);
  material.push_back(mat);
  id.push_back(pid);
  fixed.push_back(0);
  ++n_owned_;
  return n_owned_ - 1;
}

void ParticleData::reserve(std::size_t n) {
  each_array(*this, [n](auto& a) { a.reserve(n); });
}

void ParticleData::clear() {
  each_array(*this, [](auto& a) { a.clear(); });
  n_owned_ = 0;
}

void ParticleData::permute(const std::vector<std::uint32_t>& new_to_old) {
  if (new_to_old.size() != n_owned_)
    throw std::logic_error("ParticleData::permute: permutation size differs from owned count");
  each_array(*this, [&](auto& a) {
    std::vector<typename std::remove_reference_t<decltype(a)>::value_type> scratch;
    permute_array(a, new_to_old, scratch);
  });
}

void ParticleData::pack(std::size_t i, double* out) const {
  std::size_t k = 0;
  each_array(*this, [&](const auto& a) { out[k++] = static_cast<double>(a[i]); });
}

std::size_t ParticleData::append_packed(const double* in, bool ghost) {
  if (!ghost && n_ghost() != 0) throw std::logic_error("ParticleData::append_packed: owned after ghosts");
  std::size_t k = 0;
  each_array(*this, [&](auto& a) { a.push_back(static_cast<typename std::remove_reference_t<decltype(a)>::value_type>(in[k++])); });
  if (!ghost) ++n_owned_;
  return size() - 1;
}

void ParticleData::keep_owned(const std::vector<std::uint8_t>& keep) {
  drop_ghosts();
  std::vector<std::uint32_t> kept;
  for (std::size_t i = 0; i < n_owned_; ++i)
    if (keep[i]) kept.push_back(static_cast<std::uint32_t>(i));
  auto compact = [&](auto& a) {
    for (std::size_t k = 0; k < kept.size(); ++k) a[k] = a[kept[k]];
    a.resize(kept.size());
  };
  each_array(*this, compact);
  n_owned_ = kept.size();
}

void ParticleData::fit_capacity(std::size_t capacity) {
  each_array(*this, [capacity](auto& a) { a.shrink_capacity(capacity); });
}

void ParticleData::drop_ghosts() {
  each_array(*this, [this](auto& a) { a.resize(n_owned_); });
}

void ParticleData::zero_forces() {
  std::fill(fx.begin(), fx.end(), 0.0);
  std::fill(fy.begin(), fy.end(), 0.0);
  std::fill(fz.begin(), fz.end(), 0.0);
  std::fill(tx.begin(), tx.end(), 0.0);
  std::fill(ty.begin(), ty.end(), 0.0);
  std::fill(tz.begin(), tz.end(), 0.0);
}

double ParticleData::kinetic_energy() const {
  double e = 0.0;
  for (std::size_t i = 0; i < n_owned_; ++i) {
    const double v2 = vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
    const double w2 = wx[i] * wx[i] + wy[i] * wy[i] + wz[i] * wz[i];
    e += 0.5 * mass[i] * v2 + 0.5 * w2 / inv_inertia[i];  // E = m v^2/2 + I w^2/2
  }
  return e;
}

double ParticleData::total_mass() const {
  double m = 0.0;
  for (std::size_t i = 0; i < n_owned_; ++i) m += mass[i];
  return m;
}

void ParticleData::save(std::ostream& out) const {
  bin::put(out, static_cast<std::uint64_t>(n_owned_));
  each_array(*this, [&out](const auto& a) { bin::put_array(out, a); });
}

void ParticleData::load(std::istream& in) {
  std::uint64_t n = 0;
  bin::get(in, n);
  each_array(*this, [&in](auto& a) { bin::get_array(in, a); });
  n_owned_ = static_cast<std::size_t>(n);
  if (n_owned_ > x.size() || id.size() != x.size() || fixed.size() != x.size())
    throw InputError("checkpoint is corrupt (particle arrays)");
}

}  // namespace dem
