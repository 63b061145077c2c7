#include "dem/particles.h"
#include "dem/constants.h"

#include "dem/binary_io.h"

#include <cmath>
#include <stdexcept>

namespace dem {

namespace {

template <typename T>
void permute_array(SoaArray<T>& a, const std::vector<std::uint32_t>& new_to_old,
                   std::vector<T>& scratch) {
  scratch.resize(new_to_old.size());
  for (std::size_t k = 0; k < new_to_old.size(); ++k) scratch[k] = a[new_to_old[k]];
  std::copy(scratch.begin(), scratch.end(), a.begin());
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
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    a->reserve(n);
  material.reserve(n);
  id.reserve(n);
  fixed.reserve(n);
}

void ParticleData::clear() {
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    a->clear();
  material.clear();
  id.clear();
  fixed.clear();
  n_owned_ = 0;
}

void ParticleData::permute(const std::vector<std::uint32_t>& new_to_old) {
  if (new_to_old.size() != n_owned_)
    throw std::logic_error("ParticleData::permute: permutation size differs from owned count");
  std::vector<double> sd;
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    permute_array(*a, new_to_old, sd);
  std::vector<int> si;
  permute_array(material, new_to_old, si);
  std::vector<std::int64_t> sl;
  permute_array(id, new_to_old, sl);
  std::vector<std::uint8_t> su;
  permute_array(fixed, new_to_old, su);
}

void ParticleData::pack(std::size_t i, double* out) const {
  std::size_t k = 0;
  for (const auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                        &radius, &mass, &inv_mass, &inv_inertia})
    out[k++] = (*a)[i];
  out[k++] = static_cast<double>(material[i]);
  out[k++] = static_cast<double>(id[i]);
  out[k++] = static_cast<double>(fixed[i]);
}

std::size_t ParticleData::append_packed(const double* in, bool ghost) {
  if (!ghost && n_ghost() != 0) throw std::logic_error("ParticleData::append_packed: owned after ghosts");
  std::size_t k = 0;
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    a->push_back(in[k++]);
  material.push_back(static_cast<int>(in[k++]));
  id.push_back(static_cast<std::int64_t>(in[k++]));
  fixed.push_back(static_cast<std::uint8_t>(in[k++]));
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
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    compact(*a);
  compact(material);
  compact(id);
  compact(fixed);
  n_owned_ = kept.size();
}

void ParticleData::fit_capacity(std::size_t capacity) {
  auto fit = [capacity](auto& a) { a.shrink_capacity(capacity); };
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    fit(*a);
  fit(material);
  fit(id);
  fit(fixed);
}

void ParticleData::drop_ghosts() {
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    a->resize(n_owned_);
  material.resize(n_owned_);
  id.resize(n_owned_);
  fixed.resize(n_owned_);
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
  for (const auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                        &radius, &mass, &inv_mass, &inv_inertia})
    bin::put_array(out, *a);
  bin::put_array(out, material);
  bin::put_array(out, id);
  bin::put_array(out, fixed);
}

void ParticleData::load(std::istream& in) {
  std::uint64_t n = 0;
  bin::get(in, n);
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inv_mass, &inv_inertia})
    bin::get_array(in, *a);
  bin::get_array(in, material);
  bin::get_array(in, id);
  bin::get_array(in, fixed);
  n_owned_ = static_cast<std::size_t>(n);
  if (n_owned_ > x.size() || id.size() != x.size() || fixed.size() != x.size())
    throw InputError("checkpoint is corrupt (particle arrays)");
}

}  // namespace dem
