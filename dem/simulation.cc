#include "dem/simulation.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "dem/binary_io.h"
#include "dem/errors.h"

#include <cstdio>
#include <fstream>

namespace dem {

double default_skin(const ParticleData& p) {
  double r = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) r = std::max(r, p.radius[i]);
  return 0.3 * r;
}

Simulation::Simulation(ParticleData particles, MaterialTable materials,
                       const SimulationSettings& s)
    : p_(std::move(particles)),
      materials_(std::move(materials)),
      settings_(s),
      nlist_(s.skin > 0.0 ? s.skin : std::max(default_skin(p_), 1e-12), s.contact.history_size()) {
  if (!(settings_.dt > 0.0)) throw InputError("time step must be positive");
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (p_.material[i] < 0 || p_.material[i] >= materials_.size())
      throw InputError("particle " + std::to_string(p_.id[i]) + " has an unknown material index");
  materials_.finalize();
}

std::size_t Simulation::add_wall(std::unique_ptr<Wall> w) {
  if (w->material() < 0 || w->material() >= materials_.size())
    throw InputError("wall '" + w->name() + "' has an unknown material index");
  walls_.push_back(std::move(w));
  force_rebuild_ = true;
  return walls_.size() - 1;
}

std::size_t Simulation::add_body(std::unique_ptr<RigidBody> b) {
  bodies_.push_back(std::move(b));
  if (initialised_) bodies_.back()->update(*this, false);
  return bodies_.size() - 1;
}

void Simulation::rebuild_lists() {
  const bool sort = settings_.sort_interval > 0 &&
                    (nlist_.n_builds() == 0 ||
                     step_ - last_sort_step_ >= static_cast<std::size_t>(settings_.sort_interval));
  std::vector<std::uint32_t> order;
  if (sort && p_.n_ghost() == 0 && p_.n_owned() > 1) {
    order = nlist_.sort_order(p_);
    p_.permute(order);
    last_sort_step_ = step_;
  }
  const std::vector<std::uint32_t>* perm = order.empty() ? nullptr : &order;
  nlist_.build(p_, perm);
  for (auto& w : walls_) w->rebuild(p_, nlist_.skin(), nlist_.history_size(), perm);
  force_rebuild_ = false;
}

template <bool kRolling, bool kRecord>
void Simulation::pair_forces() {
  const auto& off = nlist_.offsets();
  const auto& nb = nlist_.neighbors();
  double* hist = nlist_.history().data();
  std::uint8_t* __restrict touch = nlist_.touching().data();
  const int hs = nlist_.history_size();
  const double dt = settings_.dt;
  const RollingModel rolling = settings_.contact.rolling;
  double* __restrict x = p_.x.data();
  double* __restrict y = p_.y.data();
  double* __restrict z = p_.z.data();
  const double* __restrict vx = p_.vx.data();
  const double* __restrict vy = p_.vy.data();
  const double* __restrict vz = p_.vz.data();
  const double* __restrict wx = p_.wx.data();
  const double* __restrict wy = p_.wy.data();
  const double* __restrict wz = p_.wz.data();
  double* __restrict fx = p_.fx.data();
  double* __restrict fy = p_.fy.data();
  double* __restrict fz = p_.fz.data();
  double* __restrict tx = p_.tx.data();
  double* __restrict ty = p_.ty.data();
  double* __restrict tz = p_.tz.data();
  const double* __restrict rad = p_.radius.data();
  const double* __restrict mass = p_.mass.data();
  const int* __restrict mat = p_.material.data();
  std::size_t contacts = 0;
  const std::size_t n = p_.n_owned();
  hit_buffer_.resize(nlist_.max_neighbors() + 1);
  std::uint32_t* __restrict hits = hit_buffer_.data();
  for (std::size_t i = 0; i < n; ++i) {  // owned range; j runs over owned and ghosts
    const double xi = x[i], yi = y[i], zi = z[i], ri = rad[i], mi = mass[i];
    const int mati = mat[i];
    double fxi = 0, fyi = 0, fzi = 0, txi = 0, tyi = 0, tzi = 0;
    // Pass 1: find the touching neighbours (a tight loop over the Verlet list); clear the
    // history of pairs that came apart.
    std::uint32_t n_hit = 0;
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
      const std::uint32_t j = nb[k];
      const double dx = xi - x[j], dy = yi - y[j], dz = zi - z[j];
      const double rsum = ri + rad[j];
      const bool hit = dx * dx + dy * dy + dz * dz < rsum * rsum;
      hits[n_hit] = k;
      n_hit += hit;
      if (!hit && touch[k]) {
        double* h = hist + static_cast<std::size_t>(k) * hs;
        for (int c = 0; c < hs; ++c) h[c] = 0.0;
        touch[k] = 0;
      }
    }
    contacts += n_hit;
    // Pass 2: contact forces.
    for (std::uint32_t m = 0; m < n_hit; ++m) {
      const std::uint32_t k = hits[m];
      const std::uint32_t j = nb[k];
      touch[k] = 1;
      double* h = hist + static_cast<std::size_t>(k) * hs;
      const double dx = xi - x[j], dy = yi - y[j], dz = zi - z[j];
      const double rsq = dx * dx + dy * dy + dz * dz;
      const double rsum = ri + rad[j];
      const double dist = std::sqrt(rsq);
      const double inv = 1.0 / dist;
      const Vec3 nrm{dx * inv, dy * inv, dz * inv};  // from j to i
      const double overlap = rsum - dist;
      const double rj = rad[j], mj = mass[j];
      const double r_eff = ri * rj / rsum;        // 1/R* = 1/R_i + 1/R_j
      const double m_eff = mi * mj / (mi + mj);   // 1/m* = 1/m_i + 1/m_j
      // Surface velocity of i relative to j: v_i - v_j - (r_i w_i + r_j w_j) x n
      const Vec3 wsum{ri * wx[i] + rj * wx[j], ri * wy[i] + rj * wy[j], ri * wz[i] + rj * wz[j]};
      const Vec3 v_rel = Vec3{vx[i] - vx[j], vy[i] - vy[j], vz[i] - vz[j]} - cross(wsum, nrm);
      const PairCoefficients& pc = materials_.pair(mati, mat[j]);
      const ContactForce f = hertz_mindlin(pc, r_eff, m_eff, overlap, nrm, v_rel, dt, h);
      const Vec3 ft = f.tangential;
      const double Fx = f.normal.x + ft.x, Fy = f.normal.y + ft.y, Fz = f.normal.z + ft.z;
      fxi += Fx; fyi += Fy; fzi += Fz;
      fx[j] -= Fx; fy[j] -= Fy; fz[j] -= Fz;
      // Torque on i: (-r_i n) x F_t; on j: (r_j n) x (-F_t) = -r_j n x F_t.
      const Vec3 nxf = cross(nrm, ft);
      txi -= ri * nxf.x; tyi -= ri * nxf.y; tzi -= ri * nxf.z;
      tx[j] -= rj * nxf.x; ty[j] -= rj * nxf.y; tz[j] -= rj * nxf.z;
      if constexpr (kRolling) {
        if (pc.rolling_friction > 0.0) {
          const Vec3 wrel{wx[i] - wx[j], wy[i] - wy[j], wz[i] - wz[j]};
          const Vec3 m = rolling_torque(rolling, pc.rolling_friction, r_eff, f.kn,
                                        norm(f.normal), nrm, wrel, dt, h + 3);
          txi += m.x; tyi += m.y; tzi += m.z;
          tx[j] -= m.x; ty[j] -= m.y; tz[j] -= m.z;
        }
      }
      if constexpr (kRecord)
        records_.push_back({Vec3{xi, yi, zi}, Vec3{x[j], y[j], z[j]}, f.normal, ft, -1});
    }
    fx[i] += fxi; fy[i] += fyi; fz[i] += fzi;
    tx[i] += txi; ty[i] += tyi; tz[i] += tzi;
  }
  stats_.pair_contacts = contacts;
}

void Simulation::compute_forces() {
  const std::size_t n = p_.n_owned();
  const Vec3 g = settings_.gravity;
  {
    double* __restrict fx = p_.fx.data(); double* __restrict fy = p_.fy.data();
    double* __restrict fz = p_.fz.data(); double* __restrict tx = p_.tx.data();
    double* __restrict ty = p_.ty.data(); double* __restrict tz = p_.tz.data();
    const double* __restrict m = p_.mass.data();
    for (std::size_t i = 0; i < n; ++i) {  // owned range: gravity, torques cleared
      fx[i] = m[i] * g.x; fy[i] = m[i] * g.y; fz[i] = m[i] * g.z;
      tx[i] = 0.0; ty[i] = 0.0; tz[i] = 0.0;
    }
    for (std::size_t i = n; i < p_.size(); ++i) {  // ghost range: cleared
      fx[i] = fy[i] = fz[i] = tx[i] = ty[i] = tz[i] = 0.0;
    }
  }
  const bool record = record_next_;
  records_.clear();
  const bool rolling = settings_.contact.rolling != RollingModel::none;
  if (rolling) {
    if (record) pair_forces<true, true>(); else pair_forces<true, false>();
  } else {
    if (record) pair_forces<false, true>(); else pair_forces<false, false>();
  }
  ForceContext ctx{p_, materials_, settings_.contact, settings_.dt, record ? &records_ : nullptr, 0};
  for (std::size_t k = 0; k < walls_.size(); ++k) {
    ctx.wall_index = static_cast<int>(k);
    walls_[k]->reset_load();
    walls_[k]->compute(ctx);
  }
  stats_.wall_contacts = ctx.n_contacts;
  record_next_ = false;
}

void Simulation::setup() {
  rebuild_lists();
  compute_forces();
  for (auto& b : bodies_) b->update(*this, false);
  initialised_ = true;
}

namespace {
// Velocity-Verlet passes over the owned range [0, n). `kicks` half kicks v += dt/2 F/m,
// w += dt/2 T/I (two: the end of one step and the start of the next, in one pass), then,
// if `move`, the drift x += dt v, returning the largest squared displacement since the
// neighbour list was built. Fixed particles keep their velocities.
template <int kKicks, bool kMove>
double integrate(ParticleData& p, std::size_t n, double dt, const NeighborList& nl) {
  const double half = 0.5 * dt;
  double* __restrict x = p.x.data(); double* __restrict y = p.y.data();
  double* __restrict z = p.z.data();
  double* __restrict vx = p.vx.data(); double* __restrict vy = p.vy.data();
  double* __restrict vz = p.vz.data(); double* __restrict wx = p.wx.data();
  double* __restrict wy = p.wy.data(); double* __restrict wz = p.wz.data();
  const double* __restrict fx = p.fx.data(); const double* __restrict fy = p.fy.data();
  const double* __restrict fz = p.fz.data(); const double* __restrict tx = p.tx.data();
  const double* __restrict ty = p.ty.data(); const double* __restrict tz = p.tz.data();
  const double* __restrict im = p.inv_mass.data();
  const double* __restrict ii = p.inv_inertia.data();
  const std::uint8_t* __restrict fixed = p.fixed.data();
  const bool ref = kMove && nl.has_reference(n);
  const double* __restrict x0 = nl.x_at_build();
  const double* __restrict y0 = nl.y_at_build();
  const double* __restrict z0 = nl.z_at_build();
  double dmax2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double mobile = fixed[i] ? 0.0 : half;
    const double a = im[i] * mobile, b = ii[i] * mobile;
    double ux = vx[i], uy = vy[i], uz = vz[i];
    for (int k = 0; k < kKicks; ++k) {
      ux += a * fx[i]; uy += a * fy[i]; uz += a * fz[i];
      wx[i] += b * tx[i]; wy[i] += b * ty[i]; wz[i] += b * tz[i];
    }
    vx[i] = ux; vy[i] = uy; vz[i] = uz;
    if constexpr (kMove) {
      x[i] += dt * ux; y[i] += dt * uy; z[i] += dt * uz;
      if (ref) {
        const double dx = x[i] - x0[i], dy = y[i] - y0[i], dz = z[i] - z0[i];
        dmax2 = std::max(dmax2, dx * dx + dy * dy + dz * dz);
      }
    }
  }
  return dmax2;
}
}  // namespace

void Simulation::finish_step(double max_displacement2) {
  const double dt = settings_.dt;
  double wall_motion = 0.0;
  for (auto& w : walls_) {
    w->advance(dt);
    wall_motion = std::max(wall_motion, w->displacement_since_rebuild());
  }
  time_ += dt;
  ++step_;
  if (force_rebuild_ || nlist_.needs_rebuild(max_displacement2, p_.n_owned(), wall_motion))
    rebuild_lists();
  compute_forces();
  for (auto& b : bodies_) b->update(*this, true);
  for (auto& h : hooks_) h(*this);
}

void Simulation::step() { run(1); }

void Simulation::run(std::size_t n_steps) {
  if (n_steps == 0) return;
  if (!initialised_) setup();
  const double dt = settings_.dt;
  const std::size_t n = p_.n_owned();
  // Velocity Verlet; the closing half kick of one step and the opening half kick and drift
  // of the next run as one pass over the particles (the same operations in the same order).
  finish_step(integrate<1, true>(p_, n, dt, nlist_));
  for (std::size_t s = 1; s < n_steps; ++s) finish_step(integrate<2, true>(p_, n, dt, nlist_));
  integrate<1, false>(p_, n, dt, nlist_);
}

double Simulation::coordination_number() const {
  return p_.n_owned() > 0 ? 2.0 * static_cast<double>(stats_.pair_contacts) / p_.n_owned() : 0.0;
}

void Simulation::check_state() const {
  for (std::size_t i = 0; i < p_.n_owned(); ++i) {
    const double s = p_.x[i] + p_.y[i] + p_.z[i] + p_.vx[i] + p_.vy[i] + p_.vz[i] + p_.wx[i] +
                     p_.wy[i] + p_.wz[i];
    if (!std::isfinite(s)) {
      std::ostringstream m;
      m << "non-finite state of particle id " << p_.id[i] << " at step " << step_ << " (t = "
        << time_ << " s): the time step is likely too large or an overlap was huge";
      throw SimulationError(m.str());
    }
  }
}

namespace {
// Format 2 added the rigid bodies' rotational springs and tilt angles; format 1 files load
// with those zero.
constexpr char kCheckpointMagic[8] = {'G', 'B', 'D', 'E', 'M', 'C', 'K', '2'};
}

void Simulation::save_checkpoint(const std::string& path, const std::string& extra) const {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("checkpoint '" + path + "': cannot write");
    out.write(kCheckpointMagic, sizeof kCheckpointMagic);
    bin::put(out, settings_.dt);
    bin::put(out, time_);
    bin::put(out, static_cast<std::uint64_t>(step_));
    bin::put(out, static_cast<std::uint64_t>(last_sort_step_));
    bin::put(out, initialised_);
    bin::put(out, force_rebuild_);
    bin::put(out, stats_);
    p_.save(out);
    nlist_.save(out);
    bin::put(out, static_cast<std::uint64_t>(walls_.size()));
    for (const auto& w : walls_) w->save(out);
    bin::put(out, static_cast<std::uint64_t>(bodies_.size()));
    for (const auto& b : bodies_) b->save(out);
    bin::put_string(out, extra);
    // The materials' friction may have been changed during the run.
    for (int i = 0; i < materials_.size(); ++i)
      for (int j = 0; j < materials_.size(); ++j) bin::put(out, materials_.pair(i, j).friction);
    out.flush();
    if (!out) throw InputError("checkpoint '" + path + "': write failed (disk full?)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw InputError("checkpoint '" + path + "': cannot rename the temporary file into place");
}

std::string Simulation::load_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("checkpoint '" + path + "': cannot open (no such file?)");
  try {
    char magic[sizeof kCheckpointMagic];
    in.read(magic, sizeof magic);
    if (!in || !std::equal(magic, magic + 7, kCheckpointMagic) || (magic[7] != '1' && magic[7] != '2'))
      throw InputError("not a checkpoint of this program");
    const int format = magic[7] - '0';
    double dt = 0;
    bin::get(in, dt);
    if (dt != settings_.dt) throw InputError("its time step differs from this run's");
    std::uint64_t step = 0, sort = 0, n = 0;
    bin::get(in, time_);
    bin::get(in, step);
    bin::get(in, sort);
    step_ = static_cast<std::size_t>(step);
    last_sort_step_ = static_cast<std::size_t>(sort);
    bin::get(in, initialised_);
    bin::get(in, force_rebuild_);
    bin::get(in, stats_);
    p_.load(in);
    nlist_.load(in);
    bin::get(in, n);
    if (n != walls_.size()) throw InputError("it holds " + std::to_string(n) + " walls, this run " + std::to_string(walls_.size()));
    for (auto& w : walls_) w->load(in);
    bin::get(in, n);
    if (n != bodies_.size()) throw InputError("it holds " + std::to_string(n) + " rigid bodies, this run " + std::to_string(bodies_.size()));
    for (auto& b : bodies_) b->load(in, format);
    std::string extra;
    bin::get_string(in, extra);
    for (int i = 0; i < materials_.size(); ++i)
      for (int j = 0; j < materials_.size(); ++j) {
        double mu = 0;
        bin::get(in, mu);
        materials_.set_friction_now(i, j, mu);
      }
    return extra;
  } catch (const InputError& e) {
    throw InputError("checkpoint '" + path + "': " + e.what());
  }
}

}  // namespace dem
