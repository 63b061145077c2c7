#include "dem/simulation.h"

#include <algorithm>
#include <cmath>
#include <cstring>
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
    : Simulation(std::move(particles), std::move(materials), s, nullptr) {}

Simulation::Simulation(ParticleData particles, MaterialTable materials,
                       const SimulationSettings& s, std::shared_ptr<Domain> domain)
    : p_(std::move(particles)),
      materials_(std::move(materials)),
      settings_(s),
      nlist_(s.skin > 0.0 ? s.skin : std::max(default_skin(p_), 1e-12), s.contact.history_size()),
      domain_(domain ? std::move(domain) : std::make_shared<Domain>()) {
  if (!(settings_.dt > 0.0)) throw InputError("time step must be positive");
  if (const char* why = settings_.contact.problem()) throw InputError(why);
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (p_.material[i] < 0 || p_.material[i] >= materials_.size())
      throw InputError("particle " + std::to_string(p_.id[i]) + " has an unknown material index");
  materials_.finalize();
  n_global_ = p_.n_owned();
  if (domain_->distributed()) {
    if (p_.n_ghost() != 0) throw InputError("a distributed simulation starts without ghosts");
    domain_->partition(p_);
  }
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
  if (initialised_) update_body(*bodies_.back(), false);
  return bodies_.size() - 1;
}

// Adds this process's glued particles of b to f and m: their contact forces (gravity taken
// out) and their moments about the body's position.
void Simulation::add_local_glued(const RigidBody& b, Vec3& f, Vec3& m) const {
  const std::uint8_t tag = b.particle_tag();
  const Vec3 g = settings_.gravity, ref = b.position();
  for (std::size_t i = 0; i < p_.n_owned(); ++i) {
    if (p_.fixed[i] != tag) continue;
    const Vec3 fi = p_.force(i) - g * p_.mass[i];
    f += fi;
    m += cross(p_.position(i) - ref, fi) + p_.torque(i);
  }
}

// The walls' loads about the body's reference point, then the glued particles' contact
// forces (gravity taken out); distributed, the glued particles' sums over the processes
// come from the step's load reduction (reduce_loads), moved to the body's present position
// (it has advanced since by one step), or, outside a step, from a reduction of their own.
BodyLoad Simulation::body_load(const RigidBody& b) const {
  BodyLoad load;
  const Vec3 ref = b.position();
  for (std::size_t w : b.walls()) {
    const Wall& wall = *walls_.at(w);
    load.force += wall.force();
    load.moment += wall.torque() + cross(wall.torque_reference() - ref, wall.force());
    load.stiffness += wall.contact_stiffness();
    load.damping += wall.contact_damping();
  }
  if (b.particle_tag() == 0) return load;
  if (!domain_->distributed()) {
    add_local_glued(b, load.force, load.moment);
    return load;
  }
  for (std::size_t k = 0; k < bodies_.size() && k < glued_.size(); ++k)
    if (bodies_[k].get() == &b && glued_[k].valid) {
      const GluedLoad& gl = glued_[k];
      load.force += gl.force;
      load.moment += gl.moment - cross(ref - gl.reference, gl.force);
      return load;
    }
  Vec3 pf, pm;
  add_local_glued(b, pf, pm);
  double v[6] = {pf.x, pf.y, pf.z, pm.x, pm.y, pm.z};
  domain_->sum(v, 6);
  load.force += Vec3{v[0], v[1], v[2]};
  load.moment += Vec3{v[3], v[4], v[5]};
  return load;
}

void Simulation::update_body(RigidBody& b, bool advance) {
  if (advance) b.advance(settings_.dt);
  b.take_load(body_load(b), settings_.dt);
  b.apply_kinematics(body_links());
}

void Simulation::call_hooks(std::vector<std::function<void(Simulation&)>>& hooks) {
  for (auto& h : hooks) h(*this);
}

// RigidBody's forms for callers that hold a Simulation (dem/rigid_body.h).
void RigidBody::attach_wall(const Simulation& sim, std::size_t k) { attach_wall(k, sim.wall(k)); }
void RigidBody::update(Simulation& sim, bool advance) { sim.update_body(*this, advance); }
void RigidBody::apply_kinematics(Simulation& sim) { apply_kinematics(sim.body_links()); }
void RigidBody::drive(Simulation& sim, int k, double velocity) { drive(k, velocity, sim.body_links()); }
void RigidBody::move_to(Simulation& sim, const Vec3& position) {
  move_to(sim.body_links(), position);
  sim.invalidate_neighbor_list();
}

// A build re-sorts the particles by cell at the first build and every sort interval.
bool Simulation::sort_due() const {
  return settings_.sort_interval > 0 &&
         (nlist_.n_builds() == 0 ||
          step_ - last_sort_step_ >= static_cast<std::size_t>(settings_.sort_interval));
}

void Simulation::rebuild_lists() {
  if (domain_->distributed()) {
    rebuild_lists_distributed();
    return;
  }
  const bool sort = sort_due();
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

// Distributed build (dem/domain.h). Each owned particle's contact history travels with it
// as a payload record: its pair entries (the number of entries, then per entry the other
// particle's id, the touching flag and the history of this particle relative to the other),
// then one record per wall. A pair of two owned particles is entered in both records, so
// that it survives either one leaving; a pair with a ghost is kept by both processes.
void Simulation::pack_history(ParticlePayload& payload) const {
  const std::size_t n = p_.n_owned();
  const int hs = nlist_.history_size();
  const auto& off = nlist_.offsets();
  const auto& nb = nlist_.neighbors();
  const auto& hist = nlist_.history();
  const auto& touch = nlist_.touching();
  const bool listed = off.size() == n + 1;  // the list matches the particles
  // Entries per particle, in a flat array with per-particle starts (two passes).
  const std::size_t entry = 2 + static_cast<std::size_t>(hs);
  std::vector<std::size_t> count(n + 1, 0);
  auto live = [&](std::uint32_t k) {
    if (touch[k]) return true;
    for (int h = 0; h < hs; ++h)
      if (hist[static_cast<std::size_t>(k) * hs + h] != 0.0) return true;
    return false;
  };
  if (listed)
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
        if (!live(k)) continue;
        ++count[i + 1];
        if (nb[k] < n) ++count[nb[k] + 1];
      }
  for (std::size_t i = 0; i < n; ++i) count[i + 1] += count[i];
  // The records are laid out first (count, room for the pair entries, the walls' records),
  // then the entries are written into their room: one buffer, sized once, no second copy.
  payload.clear();
  payload.data.reserve(n * (1 + walls_.size() * (1 + static_cast<std::size_t>(hs))) + count[n] * entry);
  payload.offset.reserve(n + 1);
  std::vector<std::size_t> fill(n);
  for (std::size_t i = 0; i < n; ++i) {
    payload.data.push_back(static_cast<double>(count[i + 1] - count[i]));
    fill[i] = payload.data.size();
    payload.data.resize(payload.data.size() + (count[i + 1] - count[i]) * entry);
    for (const auto& w : walls_) w->pack_history(i, payload.data);
    payload.close_particle();
  }
  auto put = [&](std::size_t self, std::int64_t other, double touching, const double* h, double sign) {
    double* e = &payload.data[fill[self]];
    fill[self] += entry;
    e[0] = static_cast<double>(other);
    e[1] = touching;
    for (int c = 0; c < hs; ++c) e[2 + c] = sign * h[c];
  };
  if (listed)
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
        if (!live(k)) continue;
        const double* h = &hist[static_cast<std::size_t>(k) * hs];
        const std::uint32_t j = nb[k];
        put(i, p_.id[j], touch[k], h, 1.0);
        if (j < n) put(j, p_.id[i], touch[k], h, -1.0);
      }
}

void Simulation::unpack_history(const ParticlePayload& payload, const std::vector<std::uint32_t>* order) {
  const std::size_t n = p_.n_owned();
  const int hs = nlist_.history_size();
  const std::size_t entry = 2 + static_cast<std::size_t>(hs);
  const auto& off = nlist_.offsets();
  const auto& nb = nlist_.neighbors();
  auto& hist = nlist_.history();
  auto& touch = nlist_.touching();
  std::vector<const double*> wall_records(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double* r = payload.begin(order ? (*order)[i] : i);
    const auto ne = static_cast<std::size_t>(r[0]);
    const double* e = r + 1;
    for (std::uint32_t k = off[i]; k < off[i + 1]; ++k) {
      const auto other = static_cast<double>(p_.id[nb[k]]);
      for (std::size_t m = 0; m < ne; ++m) {
        const double* x = e + m * entry;
        if (x[0] != other) continue;
        touch[k] = static_cast<std::uint8_t>(x[1]);
        std::copy(x + 2, x + 2 + hs, &hist[static_cast<std::size_t>(k) * hs]);
        break;
      }
    }
    wall_records[i] = e + ne * entry;
  }
  for (auto& w : walls_) w->unpack_history(n, wall_records);
}

void Simulation::rebuild_lists_distributed() {
  ParticlePayload payload;
  pack_history(payload);  // before the ghosts go: the entries name them by id
  domain_->migrate(p_, payload);
  build_from_payload(payload);
}

void Simulation::build_from_payload(ParticlePayload& payload) {
  n_global_ = static_cast<std::size_t>(domain_->sum(static_cast<std::uint64_t>(p_.n_owned())));
  const bool sort = sort_due();
  std::vector<std::uint32_t> order;
  if (sort && p_.n_owned() > 1) {
    // The payload stays in the old order; particle i's record is record order[i].
    order = nlist_.sort_order(p_);
    p_.permute(order);
    last_sort_step_ = step_;
  }
  double r_max = 0.0;
  for (std::size_t i = 0; i < p_.n_owned(); ++i) r_max = std::max(r_max, p_.radius[i]);
  r_max = domain_->max(r_max);
  domain_->build_ghosts(p_, 2.0 * r_max + nlist_.skin());
  nlist_.build(p_, nullptr, false);
  unpack_history(payload, order.empty() ? nullptr : &order);
  for (auto& w : walls_) w->rebuild(p_, nlist_.skin(), nlist_.history_size(), nullptr);
  force_rebuild_ = false;
}

namespace {
// Touching pairs are gathered into batches of kPairBatch contacts (structure of arrays);
// the contact law runs as one branch-free loop over a batch, which the compiler vectorises,
// and the forces are then added to the particles in the order of the pairs.
constexpr std::size_t kPairBatch = 64;
// Columns of the batch: inputs (gathered), the pair coefficients (unless uniform), the
// history (in/out) and the results.
enum PairColumn : std::size_t {
  kDx, kDy, kDz, kRi, kRj, kMi, kMj, kDvx, kDvy, kDvz, kWsx, kWsy, kWsz,
  kEstar, kGstar, kDamping, kFriction, kSx, kSy, kSz,
  kFx, kFy, kFz, kTix, kTiy, kTiz, kTjx, kTjy, kTjz,  // force on i, torques on i and j
  kNx, kNy, kNz, kFn, kFtx, kFty, kFtz, kKn, kReff, kPairColumns
};

// Contact law `law` (dem/contact_law.h) for the first nb contacts of a batch; b holds
// kPairColumns columns of kPairBatch doubles. kUniform: every contact has the coefficients
// *uniform (the coefficient columns are not read).
template <typename Law, bool kUniform>
void pair_batch_law(double* __restrict b, std::size_t nb, double dt,
                    const PairCoefficients& uniform, const Law& law) {
  auto col = [b](PairColumn f) { return b + static_cast<std::size_t>(f) * kPairBatch; };
  const double* __restrict dxa = col(kDx); const double* __restrict dya = col(kDy);
  const double* __restrict dza = col(kDz); const double* __restrict ria = col(kRi);
  const double* __restrict rja = col(kRj); const double* __restrict mia = col(kMi);
  const double* __restrict mja = col(kMj); const double* __restrict dvxa = col(kDvx);
  const double* __restrict dvya = col(kDvy); const double* __restrict dvza = col(kDvz);
  const double* __restrict wsxa = col(kWsx); const double* __restrict wsya = col(kWsy);
  const double* __restrict wsza = col(kWsz); const double* __restrict esa = col(kEstar);
  const double* __restrict gsa = col(kGstar); const double* __restrict dma = col(kDamping);
  const double* __restrict mua = col(kFriction);
  double* __restrict sxa = col(kSx); double* __restrict sya = col(kSy);
  double* __restrict sza = col(kSz);
  double* __restrict fxa = col(kFx); double* __restrict fya = col(kFy);
  double* __restrict fza = col(kFz);
  double* __restrict tixa = col(kTix); double* __restrict tiya = col(kTiy);
  double* __restrict tiza = col(kTiz); double* __restrict tjxa = col(kTjx);
  double* __restrict tjya = col(kTjy); double* __restrict tjza = col(kTjz);
  double* __restrict nxa = col(kNx); double* __restrict nya = col(kNy);
  double* __restrict nza = col(kNz); double* __restrict fna = col(kFn);
  double* __restrict ftxa = col(kFtx); double* __restrict ftya = col(kFty);
  double* __restrict ftza = col(kFtz); double* __restrict kna = col(kKn);
  double* __restrict reffa = col(kReff);
  for (std::size_t m = 0; m < nb; ++m) {
    const double dx = dxa[m], dy = dya[m], dz = dza[m];
    const double ri = ria[m], rj = rja[m], mi = mia[m], mj = mja[m];
    const double rsum = ri + rj;
    const double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double inv = 1.0 / dist;
    const double nx = dx * inv, ny = dy * inv, nz = dz * inv;  // from j to i
    const double overlap = rsum - dist;
    const double r_eff = ri * rj / rsum;       // 1/R* = 1/R_i + 1/R_j
    const double m_eff = mi * mj / (mi + mj);  // 1/m* = 1/m_i + 1/m_j
    // Surface velocity of i relative to j: v_i - v_j - (r_i w_i + r_j w_j) x n
    const double wsx = wsxa[m], wsy = wsya[m], wsz = wsza[m];
    const double vx = dvxa[m] - (wsy * nz - wsz * ny);
    const double vy = dvya[m] - (wsz * nx - wsx * nz);
    const double vz = dvza[m] - (wsx * ny - wsy * nx);
    double sx = sxa[m], sy = sya[m], sz = sza[m];
    double fn, ftx, fty, ftz, kn, gamma_n;
    law(kUniform ? uniform.e_star : esa[m], kUniform ? uniform.g_star : gsa[m],
        kUniform ? uniform.damping : dma[m], kUniform ? uniform.friction : mua[m], r_eff, m_eff,
        overlap, nx, ny, nz, vx, vy, vz, dt, sx, sy, sz, fn, ftx, fty, ftz, kn, gamma_n);
    sxa[m] = sx; sya[m] = sy; sza[m] = sz;
    // Force on i (j takes its negative); torque on i: (-r_i n) x F_t = -r_i (n x F_t), on j:
    // (r_j n) x (-F_t) = -r_j (n x F_t). Stored as the products r (n x F_t) subtracted later.
    const double fnx = nx * fn, fny = ny * fn, fnz = nz * fn;
    fxa[m] = fnx + ftx; fya[m] = fny + fty; fza[m] = fnz + ftz;
    const double cx = ny * ftz - nz * fty, cy = nz * ftx - nx * ftz, cz = nx * fty - ny * ftx;
    tixa[m] = ri * cx; tiya[m] = ri * cy; tiza[m] = ri * cz;
    tjxa[m] = rj * cx; tjya[m] = rj * cy; tjza[m] = rj * cz;
    nxa[m] = nx; nya[m] = ny; nza[m] = nz;
    fna[m] = fn; ftxa[m] = ftx; ftya[m] = fty; ftza[m] = ftz;
    kna[m] = kn; reffa[m] = r_eff;
  }
}
}  // namespace

template <typename Law, bool kRolling, bool kRecord>
void Simulation::pair_forces(const Law& law) {
  const std::uint32_t* __restrict off = nlist_.offsets().data();
  const std::uint32_t* __restrict nb = nlist_.neighbors().data();
  double* __restrict hist = nlist_.history().data();
  std::uint8_t* __restrict touch = nlist_.touching().data();
  const int hs = nlist_.history_size();
  const double dt = settings_.dt;
  const RollingModel rolling = settings_.contact.rolling;
  const double* __restrict x = p_.x.data();
  const double* __restrict y = p_.y.data();
  const double* __restrict z = p_.z.data();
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
  // One material for all particles (owned and ghosts): the coefficients are not gathered.
  if (n == 0) {
    stats_.pair_contacts = 0;
    return;
  }
  const bool uniform = std::all_of(mat, mat + p_.size(), [&](int m) { return m == mat[0]; });
  const PairCoefficients& pc0 = materials_.pair(mat[0], mat[0]);
  // Touching neighbours of one particle, then (from the middle) the pairs that came apart.
  const std::size_t hit_room = nlist_.max_neighbors() + 1;
  hit_buffer_.resize(2 * hit_room);
  std::uint32_t* __restrict hits = hit_buffer_.data();
  std::uint32_t* __restrict apart = hits + hit_room;
  pair_batch_.resize(kPairColumns * kPairBatch);
  pair_batch_index_.resize(3 * kPairBatch);
  double* __restrict b = pair_batch_.data();
  std::uint32_t* __restrict bi = pair_batch_index_.data();  // particle i
  std::uint32_t* __restrict bj = bi + kPairBatch;           // particle j
  std::uint32_t* __restrict bk = bj + kPairBatch;           // pair slot k
  double* __restrict const cdx = b + kDx * kPairBatch;
  double* __restrict const cdy = b + kDy * kPairBatch;
  double* __restrict const cdz = b + kDz * kPairBatch;
  double* __restrict const cri = b + kRi * kPairBatch;
  double* __restrict const crj = b + kRj * kPairBatch;
  double* __restrict const cmi = b + kMi * kPairBatch;
  double* __restrict const cmj = b + kMj * kPairBatch;
  double* __restrict const cdvx = b + kDvx * kPairBatch;
  double* __restrict const cdvy = b + kDvy * kPairBatch;
  double* __restrict const cdvz = b + kDvz * kPairBatch;
  double* __restrict const cwsx = b + kWsx * kPairBatch;
  double* __restrict const cwsy = b + kWsy * kPairBatch;
  double* __restrict const cwsz = b + kWsz * kPairBatch;
  double* __restrict const csx = b + kSx * kPairBatch;
  double* __restrict const csy = b + kSy * kPairBatch;
  double* __restrict const csz = b + kSz * kPairBatch;
  const double* __restrict const cfx = b + kFx * kPairBatch;
  const double* __restrict const cfy = b + kFy * kPairBatch;
  const double* __restrict const cfz = b + kFz * kPairBatch;
  const double* __restrict const ctix = b + kTix * kPairBatch;
  const double* __restrict const ctiy = b + kTiy * kPairBatch;
  const double* __restrict const ctiz = b + kTiz * kPairBatch;
  const double* __restrict const ctjx = b + kTjx * kPairBatch;
  const double* __restrict const ctjy = b + kTjy * kPairBatch;
  const double* __restrict const ctjz = b + kTjz * kPairBatch;
  std::size_t n_batch = 0;
  // Force and torque on the particle whose contacts are being added, committed when the
  // next particle's contacts start and at the end (the sums run in the order of the pairs).
  std::uint32_t cur = 0;
  double fxi = 0, fyi = 0, fzi = 0, txi = 0, tyi = 0, tzi = 0;
  std::size_t i = 0, q = 0, n_hit = 0;  // particle, its next touching pair, its pair count
  bool pass1 = true;                    // particle i's touching pairs are still to be found
  while (i < n) {                       // owned range; j runs over owned and ghosts
    // Fill the batch from the touching pairs of particles i, i+1, ...
    while (i < n && n_batch < kPairBatch) {
      const double xi = x[i], yi = y[i], zi = z[i], ri = rad[i];
      if (pass1) {
        // Pass 1: find the touching neighbours (a tight loop over the Verlet list); clear
        // the history of pairs that came apart.
        // Branch-free: about half of a dense packing's listed pairs touch, so a branch on
        // the test would be mispredicted at every other pair. Both lists are written at
        // every pair and their counts advance by the test's outcome.
        n_hit = 0;
        std::size_t n_apart = 0;
        const std::uint32_t k_end = off[i + 1];  // a local: the stores below may alias off
        for (std::uint32_t k = off[i]; k < k_end; ++k) {
          const std::uint32_t j = nb[k];
          const double dx = xi - x[j], dy = yi - y[j], dz = zi - z[j];
          const double rsum = ri + rad[j];
          const bool hit = dx * dx + dy * dy + dz * dz < rsum * rsum;
          hits[n_hit] = k;
          n_hit += hit;
          apart[n_apart] = k;
          n_apart += !hit & (touch[k] != 0);
        }
        for (std::size_t a = 0; a < n_apart; ++a) {
          const std::uint32_t k = apart[a];
          double* h = hist + static_cast<std::size_t>(k) * hs;
          for (int c = 0; c < hs; ++c) h[c] = 0.0;
          touch[k] = 0;
        }
        contacts += n_hit;
        q = 0;
        pass1 = false;
      }
      // Pass 2: gather the touching pairs into the batch.
      const double mi = mass[i];
      const double vxi = vx[i], vyi = vy[i], vzi = vz[i], wxi = wx[i], wyi = wy[i], wzi = wz[i];
      const std::size_t take = std::min(n_hit - q, kPairBatch - n_batch);
      for (std::size_t t = 0; t < take; ++t, ++q) {
        const std::uint32_t k = hits[q];
        const std::uint32_t j = nb[k];
        touch[k] = 1;
        const double* h = hist + static_cast<std::size_t>(k) * hs;
        const double rj = rad[j];
        const std::size_t m = n_batch + t;
        bi[m] = static_cast<std::uint32_t>(i); bj[m] = j; bk[m] = k;
        cdx[m] = xi - x[j]; cdy[m] = yi - y[j]; cdz[m] = zi - z[j];
        cri[m] = ri; crj[m] = rj; cmi[m] = mi; cmj[m] = mass[j];
        cdvx[m] = vxi - vx[j]; cdvy[m] = vyi - vy[j]; cdvz[m] = vzi - vz[j];
        cwsx[m] = ri * wxi + rj * wx[j];
        cwsy[m] = ri * wyi + rj * wy[j];
        cwsz[m] = ri * wzi + rj * wz[j];
        csx[m] = h[0]; csy[m] = h[1]; csz[m] = h[2];
      }
      n_batch += take;
      if (q == n_hit) {  // particle i done
        ++i;
        pass1 = true;
      }
    }
    if (n_batch == 0) break;
    // The contact law over the batch, then the forces in the order of the pairs.
    if (uniform) {
      pair_batch_law<Law, true>(b, n_batch, dt, pc0, law);
    } else {
      for (std::size_t m = 0; m < n_batch; ++m) {
        const PairCoefficients& pc = materials_.pair(mat[bi[m]], mat[bj[m]]);
        b[kEstar * kPairBatch + m] = pc.e_star;
        b[kGstar * kPairBatch + m] = pc.g_star;
        b[kDamping * kPairBatch + m] = pc.damping;
        b[kFriction * kPairBatch + m] = pc.friction;
      }
      pair_batch_law<Law, false>(b, n_batch, dt, pc0, law);
    }
    for (std::size_t m = 0; m < n_batch; ++m) {
      const std::uint32_t ii = bi[m], j = bj[m];
      if (ii != cur) {
        fx[cur] += fxi; fy[cur] += fyi; fz[cur] += fzi;
        tx[cur] += txi; ty[cur] += tyi; tz[cur] += tzi;
        cur = ii;
        fxi = fyi = fzi = txi = tyi = tzi = 0.0;
      }
      double* h = hist + static_cast<std::size_t>(bk[m]) * hs;
      h[0] = csx[m]; h[1] = csy[m]; h[2] = csz[m];
      const double Fx = cfx[m], Fy = cfy[m], Fz = cfz[m];
      fxi += Fx; fyi += Fy; fzi += Fz;
      fx[j] -= Fx; fy[j] -= Fy; fz[j] -= Fz;
      txi -= ctix[m]; tyi -= ctiy[m]; tzi -= ctiz[m];
      tx[j] -= ctjx[m]; ty[j] -= ctjy[m]; tz[j] -= ctjz[m];
      if constexpr (kRolling || kRecord) {
        const Vec3 nrm{b[kNx * kPairBatch + m], b[kNy * kPairBatch + m], b[kNz * kPairBatch + m]};
        const Vec3 fnv = nrm * b[kFn * kPairBatch + m];
        const Vec3 ft{b[kFtx * kPairBatch + m], b[kFty * kPairBatch + m], b[kFtz * kPairBatch + m]};
        if constexpr (kRolling) {
          const PairCoefficients& pc = materials_.pair(mat[ii], mat[j]);
          if (pc.rolling_friction > 0.0) {
            const Vec3 wrel{wx[ii] - wx[j], wy[ii] - wy[j], wz[ii] - wz[j]};
            const Vec3 mr = rolling_torque(rolling, pc.rolling_friction, b[kReff * kPairBatch + m],
                                           b[kKn * kPairBatch + m], norm(fnv), nrm, wrel, dt, h + 3);
            txi += mr.x; tyi += mr.y; tzi += mr.z;
            tx[j] -= mr.x; ty[j] -= mr.y; tz[j] -= mr.z;
          }
        }
        if constexpr (kRecord)
          if (j < n || p_.id[ii] < p_.id[j])  // a pair with a ghost: recorded once over the ranks
            records_.push_back({Vec3{x[ii], y[ii], z[ii]}, Vec3{x[j], y[j], z[j]}, fnv, ft, -1});
      }
    }
    n_batch = 0;
  }
  // The last particle with contacts (the accumulators are zero if there was none).
  fx[cur] += fxi; fy[cur] += fyi; fz[cur] += fzi;
  tx[cur] += txi; ty[cur] += tyi; tz[cur] += tzi;
  stats_.pair_contacts = contacts;
}

template <typename Law>
void Simulation::pair_forces_of(const Law& law) {
  const bool record = record_next_;
  if (settings_.contact.rolling != RollingModel::none) {
    if (record) pair_forces<Law, true, true>(law); else pair_forces<Law, true, false>(law);
  } else {
    if (record) pair_forces<Law, false, true>(law); else pair_forces<Law, false, false>(law);
  }
}

// Phases force clear to load reduction. hooks: run their hook points (not in setup()).
void Simulation::compute_forces(bool hooks) {
  for (auto& gl : glued_) gl.valid = false;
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
  if (hooks) run_hooks(StepPhase::force_clear);
  const bool record = record_next_;
  records_.clear();
  // The contact law is chosen here, once for the pair loop (dem/contact_law.h).
  with_contact_law(settings_.contact, [this](const auto& law) { pair_forces_of(law); });
  if (hooks) run_hooks(StepPhase::pair_forces);
  ForceContext ctx{p_, materials_, settings_.contact, settings_.dt, record ? &records_ : nullptr, 0};
  for (std::size_t k = 0; k < walls_.size(); ++k) {
    ctx.wall_index = static_cast<int>(k);
    walls_[k]->reset_load();
    walls_[k]->compute(ctx);
  }
  stats_.wall_contacts = ctx.n_contacts;
  record_next_ = false;
  if (hooks) run_hooks(StepPhase::wall_forces);
  if (domain_->distributed()) {
    // Contacts with ghosts: the last entries of each list (ghost indices follow the owned).
    const std::uint32_t* off = nlist_.offsets().data();
    const std::uint32_t* nb = nlist_.neighbors().data();
    const std::uint8_t* touch = nlist_.touching().data();
    std::size_t ghost_contacts = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t k = off[i + 1]; k > off[i] && nb[k - 1] >= n; --k) ghost_contacts += touch[k - 1];
    // The triangle loads only where output may read them: a step that records the contacts
    // (frames and rows ask for that) and the first force computation.
    reduce_loads(stats_.pair_contacts, ghost_contacts, ctx.n_contacts, record || !initialised_);
  }
  if (hooks) run_hooks(StepPhase::load_reduction);
}

void Simulation::reduce_loads(std::size_t local_pair_contacts, std::size_t ghost_pair_contacts,
                              std::size_t wall_contacts, bool detail) {
  // One sum for every wall's load and the contact counts (exact as doubles below 2^53).
  load_buffer_.clear();
  for (const auto& w : walls_) w->append_load(load_buffer_, detail);
  load_buffer_.push_back(static_cast<double>(local_pair_contacts - ghost_pair_contacts));
  load_buffer_.push_back(static_cast<double>(ghost_pair_contacts));
  load_buffer_.push_back(static_cast<double>(wall_contacts));
  // The bodies' glued particles, in the same reduction.
  glued_.resize(bodies_.size());
  for (std::size_t k = 0; k < bodies_.size(); ++k) {
    if (bodies_[k]->particle_tag() == 0) continue;
    Vec3 f, m;
    add_local_glued(*bodies_[k], f, m);
    load_buffer_.insert(load_buffer_.end(), {f.x, f.y, f.z, m.x, m.y, m.z});
  }
  domain_->sum(load_buffer_.data(), load_buffer_.size());
  const double* in = load_buffer_.data();
  for (auto& w : walls_) in = w->assign_load(in, detail);
  // A pair with a ghost is counted by both processes.
  stats_.pair_contacts = static_cast<std::size_t>(in[0]) + static_cast<std::size_t>(in[1]) / 2;
  stats_.wall_contacts = static_cast<std::size_t>(in[2]);
  in += 3;
  for (std::size_t k = 0; k < bodies_.size(); ++k) {
    if (bodies_[k]->particle_tag() == 0) continue;
    glued_[k] = {true, bodies_[k]->position(), {in[0], in[1], in[2]}, {in[3], in[4], in[5]}};
    in += 6;
  }
}

void Simulation::setup() {
  rebuild_lists();
  compute_forces(false);
  for (auto& b : bodies_) update_body(*b, false);
  for (auto& gl : glued_) gl.valid = false;
  initialised_ = true;
}

namespace {
// Velocity-Verlet passes over the owned range [0, n). `kicks` half kicks v += dt/2 F/m,
// w += dt/2 T/I (two: the end of one step and the start of the next, in one pass), then,
// if `move`, the drift x += dt v, returning the largest squared displacement since the
// neighbour list was built (kRef: positions at the build are known). Fixed particles keep
// their velocities (kFixed: some particles are fixed; without, the loop vectorises). The largest squared displacement is reduced on its bit pattern: for
// non-negative doubles the integer order is the numeric order, and an integer maximum
// vectorises.
template <int kKicks, bool kMove, bool kRef, bool kFixed>
std::int64_t integrate_pass(ParticleData& p, std::size_t n, double dt, const NeighborList& nl) {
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
  const double* __restrict x0 = nl.x_at_build();
  const double* __restrict y0 = nl.y_at_build();
  const double* __restrict z0 = nl.z_at_build();
  std::int64_t dmax2_bits = 0;
  // The arrays are distinct (GCC does not take __restrict on local pointers into account).
#pragma GCC ivdep
  for (std::size_t i = 0; i < n; ++i) {
    const double mobile = (kFixed && fixed[i]) ? 0.0 : half;
    const double a = im[i] * mobile, b = ii[i] * mobile;
    double ux = vx[i], uy = vy[i], uz = vz[i];
    for (int k = 0; k < kKicks; ++k) {
      ux += a * fx[i]; uy += a * fy[i]; uz += a * fz[i];
      wx[i] += b * tx[i]; wy[i] += b * ty[i]; wz[i] += b * tz[i];
    }
    vx[i] = ux; vy[i] = uy; vz[i] = uz;
    if constexpr (kMove) {
      x[i] += dt * ux; y[i] += dt * uy; z[i] += dt * uz;
      if constexpr (kRef) {
        const double dx = x[i] - x0[i], dy = y[i] - y0[i], dz = z[i] - z0[i];
        const double d2 = dx * dx + dy * dy + dz * dz;
        std::int64_t bits;
        std::memcpy(&bits, &d2, sizeof bits);
        dmax2_bits = std::max(dmax2_bits, bits);
      }
    }
  }
  return dmax2_bits;
}

template <int kKicks, bool kMove>
double integrate(ParticleData& p, std::size_t n, double dt, const NeighborList& nl) {
  const std::uint8_t* fixed = p.fixed.data();
  unsigned any_fixed = 0;
  for (std::size_t i = 0; i < n; ++i) any_fixed |= fixed[i];
  const bool ref = kMove && nl.has_reference(n);
  std::int64_t bits;
  if (any_fixed)
    bits = ref ? integrate_pass<kKicks, kMove, true, true>(p, n, dt, nl)
               : integrate_pass<kKicks, kMove, false, true>(p, n, dt, nl);
  else
    bits = ref ? integrate_pass<kKicks, kMove, true, false>(p, n, dt, nl)
               : integrate_pass<kKicks, kMove, false, false>(p, n, dt, nl);
  double dmax2;
  std::memcpy(&dmax2, &bits, sizeof dmax2);
  return dmax2;
}
}  // namespace

// The phases of a step after the initial integrate (the pass over the particles that ends
// with max_displacement2, in run()); StepPhase lists them.
void Simulation::finish_step(double max_displacement2) {
  const double dt = settings_.dt;
  time_ += dt;
  ++step_;
  run_hooks(StepPhase::initial_integrate);
  double wall_motion = 0.0;
  for (auto& w : walls_) {
    w->advance(dt);
    wall_motion = std::max(wall_motion, w->displacement_since_rebuild());
  }
  run_hooks(StepPhase::wall_motion);
  bool rebuild = force_rebuild_ || nlist_.needs_rebuild(max_displacement2, p_.n_owned(), wall_motion);
  // Distributed: every process rebuilds together; the decision travels with the ghost update.
  if (domain_->distributed()) rebuild = domain_->update_ghosts_or_rebuild(p_, rebuild);
  if (rebuild) rebuild_lists();
  run_hooks(StepPhase::neighbours);
  compute_forces(true);
  for (auto& b : bodies_) update_body(*b, true);
  run_hooks(StepPhase::body_update);
  run_hooks(StepPhase::coupling);
  run_hooks(StepPhase::end_of_step);
  for (auto& gl : glued_) gl.valid = false;  // the next drift moves the glued particles
}

void Simulation::step() { run(1); }

void Simulation::run(std::size_t n_steps) {
  if (n_steps == 0) return;
  if (!initialised_) setup();
  const double dt = settings_.dt;
  // Velocity Verlet; the closing half kick of one step and the opening half kick and drift
  // of the next run as one pass over the particles (the same operations in the same order).
  // The owned count changes when particles migrate between processes.
  finish_step(integrate<1, true>(p_, p_.n_owned(), dt, nlist_));
  for (std::size_t s = 1; s < n_steps; ++s)
    finish_step(integrate<2, true>(p_, p_.n_owned(), dt, nlist_));
  integrate<1, false>(p_, p_.n_owned(), dt, nlist_);
}

ParticleData Simulation::gather_particles() const {
  if (!domain_->distributed()) {
    ParticleData copy = p_;
    copy.drop_ghosts();
    return copy;
  }
  std::vector<double> mine(p_.n_owned() * ParticleData::kPackedValues);
  for (std::size_t i = 0; i < p_.n_owned(); ++i) p_.pack(i, &mine[i * ParticleData::kPackedValues]);
  const std::vector<double> all = domain_->gather(mine);
  ParticleData out;
  const std::size_t n = all.size() / ParticleData::kPackedValues;
  std::vector<std::pair<double, std::size_t>> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = {all[k * ParticleData::kPackedValues + 20], k};  // by id
  std::sort(order.begin(), order.end());
  out.reserve(n);
  for (const auto& [id, k] : order) out.append_packed(&all[k * ParticleData::kPackedValues], false);
  return out;
}

std::vector<ContactForceRecord> Simulation::gather_contact_records(bool walls_only) const {
  if (!domain_->distributed()) {
    if (!walls_only) return records_;
    std::vector<ContactForceRecord> walls;
    for (const auto& r : records_)
      if (r.wall >= 0) walls.push_back(r);
    return walls;
  }
  constexpr std::size_t kValues = 13;  // a, b, normal force, tangential force, wall
  std::vector<double> mine;
  mine.reserve(records_.size() * kValues);
  for (const auto& r : records_)
    if (!walls_only || r.wall >= 0)
      for (double v : {r.a.x, r.a.y, r.a.z, r.b.x, r.b.y, r.b.z, r.normal_force.x, r.normal_force.y,
                     r.normal_force.z, r.tangential_force.x, r.tangential_force.y,
                     r.tangential_force.z, static_cast<double>(r.wall)})
      mine.push_back(v);
  const std::vector<double> all = domain_->gather(mine);
  std::vector<ContactForceRecord> out(all.size() / kValues);
  for (std::size_t k = 0; k < out.size(); ++k) {
    const double* v = &all[k * kValues];
    out[k] = {Vec3{v[0], v[1], v[2]}, Vec3{v[3], v[4], v[5]}, Vec3{v[6], v[7], v[8]},
              Vec3{v[9], v[10], v[11]}, static_cast<int>(v[12])};
  }
  return out;
}

double Simulation::kinetic_energy() const {
  double e = p_.kinetic_energy();
  domain_->sum(&e, 1);
  return e;
}

double Simulation::total_mass() const {
  double m = p_.total_mass();
  domain_->sum(&m, 1);
  return m;
}

double Simulation::coordination_number() const {
  const std::size_t n = domain_->distributed() ? n_global_ : p_.n_owned();
  return n > 0 ? 2.0 * static_cast<double>(stats_.pair_contacts) / static_cast<double>(n) : 0.0;
}

void Simulation::check_state() const {
  std::string problem;
  for (std::size_t i = 0; i < p_.n_owned() && problem.empty(); ++i) {
    const double s = p_.x[i] + p_.y[i] + p_.z[i] + p_.vx[i] + p_.vy[i] + p_.vz[i] + p_.wx[i] +
                     p_.wy[i] + p_.wz[i];
    if (!std::isfinite(s)) {
      std::ostringstream m;
      m << "non-finite state of particle id " << p_.id[i] << " at step " << step_ << " (t = "
        << time_ << " s): the time step is likely too large or an overlap was huge";
      problem = m.str();
    }
  }
  // Distributed: every process throws together (a lone throw would leave the others
  // waiting in the next collective).
  if (domain_->distributed() && domain_->max(problem.empty() ? 0.0 : 1.0) > 0.0 && problem.empty())
    problem = "non-finite state of a particle of another process at step " + std::to_string(step_);
  if (!problem.empty()) throw SimulationError(problem);
}

// Walls (geometry, motion, history), bodies and the friction table as changed during the
// run: the part of the state that serial and portable checkpoints share.
void Simulation::save_walls_bodies_materials(std::ostream& out) const {
  bin::put(out, static_cast<std::uint64_t>(walls_.size()));
  for (const auto& w : walls_) w->save(out);
  bin::put(out, static_cast<std::uint64_t>(bodies_.size()));
  for (const auto& b : bodies_) b->save(out);
  bin::put(out, static_cast<std::uint64_t>(materials_.size()));
  for (int i = 0; i < materials_.size(); ++i)
    for (int j = 0; j < materials_.size(); ++j) bin::put(out, materials_.pair(i, j).friction);
}

// Time, step count and the step of the last re-sort (both checkpoint formats).
void Simulation::load_clock(std::istream& in) {
  std::uint64_t step = 0, sort = 0;
  bin::get(in, time_);
  bin::get(in, step);
  bin::get(in, sort);
  step_ = static_cast<std::size_t>(step);
  last_sort_step_ = static_cast<std::size_t>(sort);
}

void Simulation::load_walls_bodies_materials(std::istream& in) {
  std::uint64_t n = 0;
  bin::get(in, n);
  if (n != walls_.size()) throw InputError("it holds " + std::to_string(n) + " walls, this run " + std::to_string(walls_.size()));
  for (auto& w : walls_) w->load(in);
  bin::get(in, n);
  if (n != bodies_.size()) throw InputError("it holds " + std::to_string(n) + " rigid bodies, this run " + std::to_string(bodies_.size()));
  for (auto& b : bodies_) b->load(in);
  bin::get(in, n);
  if (n != static_cast<std::uint64_t>(materials_.size()))
    throw InputError("it holds " + std::to_string(n) + " materials, this run " + std::to_string(materials_.size()));
  for (int i = 0; i < materials_.size(); ++i)
    for (int j = 0; j < materials_.size(); ++j) {
      double mu = 0;
      bin::get(in, mu);
      materials_.set_friction_now(i, j, mu);
    }
}

namespace {
// First value of a portable checkpoint (a NaN pattern: a serial one starts with the time
// step, a positive number).
constexpr std::uint64_t kPortableMagic = 0xFFF8'4744'4953'5431ULL;
}  // namespace

// Portable state: the simulation's scalars, walls and bodies (from rank 0), then every
// particle (state and history record, as a migration carries them) in the order of the ids.
// It restarts on any number of processes: each keeps its share and builds its lists from the
// records. Collective; only rank 0 writes.
void Simulation::save_state_portable(std::ostream& out) const {
  ParticlePayload payload;
  pack_history(payload);
  std::vector<double> mine;
  double state[ParticleData::kPackedValues];
  for (std::size_t i = 0; i < p_.n_owned(); ++i) {
    p_.pack(i, state);
    mine.insert(mine.end(), state, state + ParticleData::kPackedValues);
    mine.push_back(static_cast<double>(payload.length(i)));
    mine.insert(mine.end(), payload.begin(i), payload.begin(i) + payload.length(i));
  }
  const std::vector<double> all = domain_->gather(mine);
  if (domain_->rank() != 0) return;
  // Records by id.
  std::vector<std::pair<double, std::size_t>> order;
  for (std::size_t at = 0; at < all.size();) {
    order.emplace_back(all[at + 20], at);  // the id (ParticleData::pack)
    at += ParticleData::kPackedValues;
    at += 1 + static_cast<std::size_t>(all[at]);
  }
  std::sort(order.begin(), order.end());
  bin::put(out, kPortableMagic);
  bin::put(out, settings_.dt);
  bin::put(out, time_);
  bin::put(out, static_cast<std::uint64_t>(step_));
  bin::put(out, static_cast<std::uint64_t>(last_sort_step_));
  bin::put(out, initialised_);
  bin::put(out, record_next_);
  bin::put(out, stats_);
  save_walls_bodies_materials(out);
  bin::put(out, static_cast<std::uint64_t>(order.size()));
  for (const auto& [id, at] : order) {
    const std::size_t len = ParticleData::kPackedValues + 1 + static_cast<std::size_t>(all[at + ParticleData::kPackedValues]);
    bin::put(out, static_cast<std::uint64_t>(len));
    out.write(reinterpret_cast<const char*>(&all[at]), static_cast<std::streamsize>(len * sizeof(double)));
  }
  if (!out) throw InputError("simulation state: write failed");
}

void Simulation::load_state_portable(std::istream& in) {
  double dt = 0;
  bin::get(in, dt);
  if (dt != settings_.dt) throw InputError("its time step differs from this run's");
  load_clock(in);
  std::uint64_t n = 0;
  bin::get(in, initialised_);
  bin::get(in, record_next_);
  bin::get(in, stats_);
  load_walls_bodies_materials(in);
  bin::get(in, n);
  if (n != n_global_)
    throw InputError("it holds " + std::to_string(n) + " particles, this run " + std::to_string(n_global_));
  ParticleData loaded;
  ParticlePayload payload;
  std::vector<double> record;
  for (std::uint64_t k = 0; k < n; ++k) {
    std::uint64_t len = 0;
    bin::get(in, len);
    if (!in || len < ParticleData::kPackedValues + 1 || len > (1u << 24))
      throw InputError("it is truncated or corrupt (particle record " + std::to_string(k) + ")");
    record.resize(static_cast<std::size_t>(len));
    in.read(reinterpret_cast<char*>(record.data()), static_cast<std::streamsize>(len * sizeof(double)));
    if (!in) throw InputError("it is truncated (particle record " + std::to_string(k) + ")");
    loaded.append_packed(record.data(), false);
    payload.data.insert(payload.data.end(), record.begin() + ParticleData::kPackedValues + 1, record.end());
    payload.close_particle();
  }
  p_ = std::move(loaded);
  domain_->partition(p_, &payload);
  build_from_payload(payload);
}

void Simulation::save_state(std::ostream& out) const {
  if (domain_->distributed()) {
    save_state_portable(out);
    return;
  }
  bin::put(out, settings_.dt);
  bin::put(out, time_);
  bin::put(out, static_cast<std::uint64_t>(step_));
  bin::put(out, static_cast<std::uint64_t>(last_sort_step_));
  bin::put(out, initialised_);
  bin::put(out, force_rebuild_);
  bin::put(out, record_next_);
  bin::put(out, stats_);
  p_.save(out);
  nlist_.save(out);
  save_walls_bodies_materials(out);
  if (!out) throw InputError("simulation state: write failed");
}

void Simulation::load_state(std::istream& in) {
  std::uint64_t first = 0;
  bin::get(in, first);
  if (first == kPortableMagic) {
    load_state_portable(in);
    return;
  }
  double dt = 0;  // a serial state starts with the time step
  std::memcpy(&dt, &first, sizeof dt);
  if (dt != settings_.dt) throw InputError("its time step differs from this run's");
  load_clock(in);
  bin::get(in, initialised_);
  bin::get(in, force_rebuild_);
  bin::get(in, record_next_);
  bin::get(in, stats_);
  // Distributed, every process reads the whole serial state, packs the contact history of
  // each particle by id, keeps its share and rebuilds its lists (as after a portable state:
  // the run continues to round-off, not bit for bit).
  const bool distributed = domain_->distributed();
  const std::size_t n_particles = distributed ? n_global_ : p_.size(), n_owned = distributed ? n_global_ : p_.n_owned();
  p_.load(in);
  if (p_.size() != n_particles || p_.n_owned() != n_owned)
    throw InputError("it holds " + std::to_string(p_.size()) + " particles, this run " + std::to_string(n_particles));
  nlist_.load(in);
  load_walls_bodies_materials(in);
  if (!distributed) return;
  ParticlePayload payload;
  pack_history(payload);
  domain_->partition(p_, &payload);
  build_from_payload(payload);
}

}  // namespace dem
