#include "coupling/plate_coupling.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <istream>
#include <sstream>
#include <stdexcept>

#include "dem/errors.h"

namespace coupling {

using dem::Vec3;

namespace {
// Plate frame <-> body frame: identity, or the turn by pi about x (y -> -y, z -> -z), which
// is its own inverse.
Vec3 flip(const Vec3& v, bool f) { return f ? Vec3{v.x, -v.y, -v.z} : v; }

std::string hex(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%a", v);
  return b;
}
double read_hex(std::istream& in) {
  std::string s;
  in >> s;
  return std::strtod(s.c_str(), nullptr);
}
}  // namespace

PlateCoupling::PlateCoupling(fem::ElasticPlate& plate, dem::Simulation& sim, std::size_t wall,
                             std::size_t body, std::size_t attach_index, bool flipped, int interval)
    : plate_(plate), mesh_wall_(dynamic_cast<const dem::MeshWall*>(&sim.wall(wall))), wall_(wall), body_(body), attach_(attach_index), flipped_(flipped), interval_(interval) {
  if (interval < 1) throw std::invalid_argument("coupling interval must be >= 1 step");
  auto* w = dynamic_cast<dem::MeshWall*>(&sim.wall(wall));
  const std::size_t n = plate.surface().vertices.size();
  if (!w || w->mesh().vertices.size() != n || sim.body(body).body_vertices(attach_index).size() != n)
    throw std::invalid_argument("PlateCoupling: wall " + std::to_string(wall) +
                                " is not a mesh wall with the FE surface's vertices on body " +
                                std::to_string(body));
  w->track_vertex_forces(true);
  load_sum_.assign(n, Vec3{});
  last_f_.assign(n, Vec3{});
}

bool PlateCoupling::step(dem::Simulation& sim) {
  if (!accumulate(sim)) return false;
  solve();
  finish(sim);
  return true;
}

bool PlateCoupling::accumulate(dem::Simulation& sim) {
  const auto& f = mesh_wall_->vertex_forces();  // no dynamic_cast on the per-step path
  const dem::RigidBody& b = sim.body(body_);
  for (std::size_t v = 0; v < f.size(); ++v) load_sum_[v] += f[v];
  // Work of the contact loads on the surface deformation (the body's rigid motion excluded:
  // that work goes to the rigid body).
  const auto& rates = b.deformation_rate(attach_);
  if (!rates.empty()) {
    double power = 0.0;
    for (std::size_t v = 0; v < f.size(); ++v) power += dot(f[v], mat_vec(b.rotation(), rates[v]));
    work_ += power * sim.dt();
  }
  if (++count_ < interval_) return false;
  count_ = 0;
  // The mean load of the interval, in the plate frame.
  const std::size_t n = load_sum_.size();
  const auto& rigid = b.body_vertices(attach_);
  pending_f_.assign(n, Vec3{});
  last_load_ = last_load_moment_ = Vec3{};
  for (std::size_t v = 0; v < n; ++v) {
    const Vec3 mean = load_sum_[v] / static_cast<double>(interval_);
    last_load_ += mean;
    // Moment about the world origin at the undeformed vertex (the FE reference configuration).
    last_load_moment_ += cross(b.position() + mat_vec(b.rotation(), rigid[v]), mean);
    pending_f_[v] = flip(mat_t_vec(b.rotation(), mean), flipped_);  // world -> body -> plate frame
    load_sum_[v] = Vec3{};
  }
  return true;
}

void PlateCoupling::solve() {
  const auto t0 = std::chrono::steady_clock::now();
  plate_.solve(pending_f_);
  solve_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void PlateCoupling::finish(dem::Simulation& sim) {
  dem::RigidBody& b = sim.body(body_);
  const std::size_t n = load_sum_.size();
  const fem::PlateSolveInfo& info = plate_.last_solve();
  ++n_solves_;
  if (info.refined) ++n_refined_;
  last_f_ = std::move(pending_f_);
  pending_f_.clear();
  energy_ = info.strain_energy;
  const std::array<double, 9> r = plate_rotation(sim);
  const Vec3 t = plate_translation(sim);
  last_reaction_ = mat_vec(r, info.reaction_force);
  last_reaction_moment_ = mat_vec(r, info.reaction_moment) + cross(t, last_reaction_);
  // Move the surface from where it is to u over the next interval. The coupling phase
  // follows the body update (dem::StepPhase), which has set this step's vertices; the rate
  // moves them from the next body update on (the offsets are unchanged now and the rate is
  // not part of the vertex velocities), so the wall is not set again here.
  const std::vector<Vec3>& u = plate_.surface_displacements();
  std::vector<Vec3> off = b.deformation(attach_);
  if (off.empty()) off.assign(n, Vec3{});
  std::vector<Vec3> rate(n);
  const double tau = interval_ * sim.dt();
  for (std::size_t v = 0; v < n; ++v) rate[v] = (flip(u[v], flipped_) - off[v]) / tau;
  b.set_deformation(attach_, std::move(off), std::move(rate));
}

double PlateCoupling::max_displacement() const {
  double m = 0.0;
  for (const Vec3& d : plate_.surface_displacements()) m = std::max(m, norm(d));
  return m;
}

double PlateCoupling::max_normal_deflection() const {
  double m = 0.0;
  for (const Vec3& d : plate_.surface_displacements()) m = std::max(m, std::fabs(d.z));
  return m;
}

std::array<double, 9> PlateCoupling::plate_rotation(const dem::Simulation& sim) const {
  const std::array<double, 9>& r = sim.body(body_).rotation();
  if (!flipped_) return r;
  return {r[0], -r[1], -r[2], r[3], -r[4], -r[5], r[6], -r[7], -r[8]};  // R diag(1, -1, -1)
}

Vec3 PlateCoupling::plate_translation(const dem::Simulation& sim) const {
  return sim.body(body_).position();
}

std::string PlateCoupling::save_state() const {
  std::ostringstream o;
  o << "plate " << load_sum_.size() << " " << count_ << " " << n_solves_ << " " << hex(work_) << "\n";
  for (const auto* vec : {&load_sum_, &last_f_})
    for (const Vec3& f : *vec) o << hex(f.x) << " " << hex(f.y) << " " << hex(f.z) << "\n";
  return o.str();
}

void PlateCoupling::load_state(std::istream& in) {
  std::string tag;
  std::size_t n = 0;
  in >> tag >> n >> count_ >> n_solves_;
  work_ = read_hex(in);
  if (!in || tag != "plate" || n != load_sum_.size())
    throw dem::InputError("checkpoint: its compliant plate state does not match this run's plate mesh");
  for (auto* vec : {&load_sum_, &last_f_})
    for (Vec3& f : *vec) {
      f.x = read_hex(in);
      f.y = read_hex(in);
      f.z = read_hex(in);
    }
  if (!in) throw dem::InputError("checkpoint: truncated compliant plate state");
  energy_ = plate_.solve(last_f_).strain_energy;  // the FE state is a function of the last load
}

}  // namespace coupling
