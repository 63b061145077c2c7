#include "dem/rigid_body.h"

#include <algorithm>
#include <cmath>
#include <istream>
#include <ostream>
#include <stdexcept>

#include "dem/binary_io.h"
#include "dem/errors.h"

namespace dem {

namespace {
// Rotation by angle |phi| about phi/|phi| (Rodrigues' formula).
std::array<double, 9> rotation_matrix(const Vec3& phi) {
  const double a = norm(phi);
  if (a == 0.0) return {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const Vec3 k = phi / a;
  const double c = std::cos(a), s = std::sin(a), t = 1.0 - c;
  return {t * k.x * k.x + c,       t * k.x * k.y - s * k.z, t * k.x * k.z + s * k.y,
          t * k.x * k.y + s * k.z, t * k.y * k.y + c,       t * k.y * k.z - s * k.x,
          t * k.x * k.z - s * k.y, t * k.y * k.z + s * k.x, t * k.z * k.z + c};
}
std::array<double, 9> matmul(const std::array<double, 9>& a, const std::array<double, 9>& b) {
  std::array<double, 9> r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}
double& comp(Vec3& v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }
}  // namespace

RigidBody::RigidBody(std::string name, const Vec3& reference, double mass, const Vec3& inertia)
    : name_(std::move(name)), position_(reference), start_(reference), mass_(mass),
      inertia_(inertia) {
  mode_.fill(DofMode::prescribed);
}

void RigidBody::attach_wall(std::size_t k, const Wall& w) {
  walls_.push_back(k);
  std::vector<Vec3> local;
  if (const auto* m = dynamic_cast<const MeshWall*>(&w)) {
    for (const Vec3& x : m->mesh().vertices) local.push_back(mat_t_vec(rotation_, x - position_));
  }
  body_vertices_.push_back(std::move(local));
  offsets_.emplace_back();
  rates_.emplace_back();
}

void RigidBody::set_deformation(std::size_t k, std::vector<Vec3> offsets, std::vector<Vec3> rates) {
  if (k >= body_vertices_.size() || offsets.size() != body_vertices_[k].size() ||
      rates.size() != offsets.size() || offsets.empty())
    throw std::invalid_argument("RigidBody::set_deformation: wall index or vertex count mismatch");
  offsets_[k] = std::move(offsets);
  rates_[k] = std::move(rates);
}

void RigidBody::set_prescribed(int k, double v) {
  mode_.at(k) = DofMode::prescribed;
  prescribed_.at(k) = v;
}

void RigidBody::set_free(int k, double applied) {
  if (!(mass_ > 0.0) || (k >= 3 && !(inertia_[k - 3] > 0.0)))
    throw InputError("rigid body '" + name_ + "': a free degree of freedom needs a positive mass / inertia");
  mode_.at(k) = DofMode::free;
  applied_.at(k) = applied;
}

void RigidBody::set_servo(int k, const ServoSettings& s) {
  if (k < 0 || k > 2) throw InputError("rigid body '" + name_ + "': servo control is for translations only");
  if (!(s.gain_factor > 0.0 && s.gain_factor < 1.0))
    throw InputError("rigid body '" + name_ + "': servo gain factor must be in (0, 1)");
  if (!(s.max_speed > 0.0)) throw InputError("rigid body '" + name_ + "': servo speed limit must be positive");
  mode_.at(k) = DofMode::servo;
  servo_.at(k) = s;
  integral_.at(k) = 0.0;
}

void RigidBody::set_servo_frame(int k, double stiffness, double damping) {
  if (k < 0 || k > 2 || mode_.at(k) != DofMode::servo)
    throw InputError("rigid body '" + name_ + "': a series frame spring needs a servo-controlled translation");
  if (!(stiffness >= 0.0) || !(damping >= 0.0))
    throw InputError("rigid body '" + name_ + "': frame spring stiffness and damping must be >= 0");
  if (stiffness > 0.0 && !(mass_ > 0.0))
    throw InputError("rigid body '" + name_ + "': a series frame spring needs a positive mass");
  frame_k_[k] = stiffness;
  frame_c_[k] = damping;
}

double RigidBody::frame_force(int k) const {
  const Vec3 x = position_;
  return frame_k_.at(k) * ((k == 0 ? x.x : (k == 1 ? x.y : x.z)) - actuator_[k]);
}

void RigidBody::drive(int k, double v, const BodyLinks& to) {
  set_prescribed(k, v);
  if (k < 3) comp(velocity_, k) = v;
  else comp(omega_, k - 3) = v;
  apply_kinematics(to);
}

void RigidBody::restore_motion(const Vec3& position, const Vec3& velocity) {
  position_ = position;
  velocity_ = velocity;
}

void RigidBody::set_spring(int k, double stiffness, double damping) {
  if (k < 0 || k > 5) throw InputError("rigid body '" + name_ + "': degree of freedom " + std::to_string(k) + " is not 0..5");
  if (k < 3 ? !(mass_ > 0.0) : !(inertia_[k - 3] > 0.0))
    throw InputError("rigid body '" + name_ + "': a spring needs a positive mass / inertia");
  if (!(stiffness >= 0.0) || !(damping >= 0.0))
    throw InputError("rigid body '" + name_ + "': spring stiffness and damping must be >= 0");
  mode_.at(k) = DofMode::spring;
  if (k < 3) {
    tspring_k_[k] = stiffness;
    tspring_c_[k] = damping;
  } else {
    spring_k_[k - 3] = stiffness;
    spring_c_[k - 3] = damping;
  }
}

double RigidBody::servo_speed(int k, double err, double resistance) {
  // Proportional-integral: the integral is frozen while the speed limit holds.
  const ServoSettings& s = servo_[k];
  const double ki = s.integral_steps > 0.0 ? 1.0 / s.integral_steps : 0.0;
  const double trial = s.gain_factor * (err + integral_[k] + ki * err) / resistance;
  if (std::fabs(trial) < s.max_speed) integral_[k] += ki * err;
  return std::clamp(s.gain_factor * (err + integral_[k]) / resistance, -s.max_speed, s.max_speed);
}

void RigidBody::advance(double dt) {
  position_ += velocity_ * dt;
  rotation_ = matmul(rotation_matrix(omega_ * dt), rotation_);
  angle_ += omega_ * dt;
  for (std::size_t a = 0; a < offsets_.size(); ++a)
    for (std::size_t v = 0; v < offsets_[a].size(); ++v) offsets_[a][v] += rates_[a][v] * dt;
}

void RigidBody::take_load(const BodyLoad& load, double dt) {
  force_ = load.force;
  moment_ = load.moment;
  stiffness_ = load.stiffness;
  damping_ = load.damping;
  // Velocities for the next step.
  for (int k = 0; k < 3; ++k) {
    double& v = comp(velocity_, k);
    switch (mode_[k]) {
      case DofMode::prescribed: v = prescribed_[k]; break;
      case DofMode::free: v += dt * (comp(force_, k) + applied_[k]) / mass_; break;
      case DofMode::spring: {
        // Spring and dashpot taken implicitly (stable for any stiffness and damping):
        // m (v' - v) / dt = F - k u' - c v', u' = u + v' dt (u: displacement since construction).
        const double kk = tspring_k_[k], cc = tspring_c_[k];
        const double u = comp(position_, k) - (k == 0 ? start_.x : (k == 1 ? start_.y : start_.z));
        v = (mass_ * v + dt * (comp(force_, k) + applied_[k] - kk * u)) / (mass_ + dt * (cc + kk * dt));
        break;
      }
      case DofMode::servo: {
        const ServoSettings& s = servo_[k];
        if (frame_k_[k] > 0.0) {
          // Servo through a series spring k_f and dashpot c_f (a compliant loading frame):
          // the actuator moves at v_a = g (F_f - F_target), F_f = k_f (x - x_a) the force the
          // frame's load cell reads, with g = alpha / (k_f dt): the rule of the direct servo,
          // F_f responding to v_a through k_f dt at once (alpha of the error per step, so the
          // servo is as fast as without the frame and only the frame's compliance differs).
          // The body follows implicitly, the dashpot on its velocity relative to the actuator:
          // m (v' - v) / dt = F - k_f (x + v' dt - x_a') - c_f (v' - v_a), x_a' = x_a + v_a dt.
          const double kf = frame_k_[k], cf = frame_c_[k];
          const double x = comp(position_, k);
          const double va = servo_speed(k, kf * (x - actuator_[k]) - s.target_force, kf * dt);
          actuator_[k] += va * dt;
          v = (mass_ * v + dt * (comp(force_, k) + applied_[k] - kf * (x - actuator_[k]) + cf * va)) /
              (mass_ + dt * (cf + kf * dt));
          break;
        }
        // Velocity servo: v = g (F - F_target) with g = alpha / (K dt + C), K and C the
        // contacts' stiffness and damping (the force error would vanish in one step for
        // alpha = 1; C keeps the loop stable where the force responds to the velocity), and
        // |v| <= v_max.
        const double err = comp(force_, k) - s.target_force;
        const double resistance = stiffness_ * dt + damping_;
        if (resistance > 0.0) {
          v = servo_speed(k, err, resistance);
        } else {
          integral_[k] = 0.0;
          v = err > 0.0 ? s.max_speed : (err < 0.0 ? -s.max_speed : 0.0);
        }
        break;
      }
    }
  }
  const double inertia[3] = {inertia_.x, inertia_.y, inertia_.z};
  for (int k = 0; k < 3; ++k) {
    double& w = comp(omega_, k);
    double m = comp(moment_, k) + applied_[k + 3];
    switch (mode_[k + 3]) {
      case DofMode::prescribed: w = prescribed_[k + 3]; continue;
      case DofMode::spring: {
        // Spring and dashpot, the dashpot taken implicitly (stable for any damping):
        // I (w' - w) / dt = M - k angle' - c w', angle' = angle + w' dt.
        const double kk = spring_k_[k], cc = spring_c_[k];
        const double a = comp(angle_, k);
        w = (inertia[k] * w + dt * (m - kk * a)) / (inertia[k] + dt * (cc + kk * dt));
        continue;
      }
      default: break;
    }
    w += dt * m / inertia[k];
  }
}

void RigidBody::apply_kinematics(const BodyLinks& to) {
  const double dt = to.dt;
  const Vec3 next = position_ + velocity_ * dt;  // where the body is at the next force computation
  const bool rotating = norm2(omega_) > 0.0;
  for (std::size_t a = 0; a < walls_.size(); ++a) {
    Wall& w = *to.walls.at(walls_[a]);
    if (auto* m = dynamic_cast<MeshWall*>(&w)) {
      const auto& local = body_vertices_[a];
      const auto& off = offsets_[a];
      std::vector<Vec3>& pos = vertex_buf_;
      std::vector<Vec3>& vel = velocity_buf_;
      pos.resize(local.size());
      vel.resize(local.size());
      for (std::size_t v = 0; v < local.size(); ++v) {
        const Vec3 r = mat_vec(rotation_, off.empty() ? local[v] : local[v] + off[v]);
        pos[v] = position_ + r;
        vel[v] = velocity_ + cross(omega_, r);
        // The deformation rate is not part of the wall velocity the contact law sees: the
        // deformation is a quasi-static FE response, and the contact's viscous damping acting
        // on a rate made of two quasi-static solutions feeds back into the next solution
        // with gain gamma_n C / tau (C the surface compliance, tau the coupling interval),
        // which is unstable for tau < 2 gamma_n C (docs/coupling.md). The surface still moves
        // with the deformation (the positions are set from the offsets every step).
      }
      m->swap_vertices(pos, vel);
    } else {
      if (rotating)
        throw SimulationError("rigid body '" + name_ + "': wall '" + w.name() +
                              "' is a plane or cylinder and cannot rotate");
      w.set_velocity(velocity_);
    }
    w.set_torque_reference(next);
  }
  if (particle_tag_ != 0) {
    ParticleData& p = to.particles;
    for (std::size_t i = 0; i < p.n_owned(); ++i) {
      if (p.fixed[i] != particle_tag_) continue;
      p.set_velocity(i, velocity_ + cross(omega_, p.position(i) - position_));
      p.set_omega(i, omega_);
    }
  }
}

void RigidBody::move_to(const BodyLinks& to, const Vec3& position) {
  const Vec3 shift = position - position_;
  if (particle_tag_ != 0) {
    ParticleData& p = to.particles;
    for (std::size_t i = 0; i < p.n_owned(); ++i)
      if (p.fixed[i] == particle_tag_) p.set_position(i, p.position(i) + shift);
  }
  position_ = position;
  velocity_ = omega_ = Vec3{};
  apply_kinematics(to);
  for (std::size_t w : walls_)
    if (!dynamic_cast<MeshWall*>(to.walls.at(w).get())) to.walls.at(w)->translate(shift);
}

void RigidBody::save(std::ostream& out) const {
  bin::put_string(out, name_);
  bin::put(out, position_); bin::put(out, start_); bin::put(out, velocity_); bin::put(out, omega_);
  bin::put(out, rotation_); bin::put(out, prescribed_); bin::put(out, applied_); bin::put(out, mode_);
  bin::put(out, servo_); bin::put(out, force_); bin::put(out, moment_); bin::put(out, stiffness_);
  bin::put(out, damping_); bin::put(out, integral_);
  bin::put(out, spring_k_); bin::put(out, spring_c_); bin::put(out, angle_);
  bin::put(out, tspring_k_); bin::put(out, tspring_c_);
  bin::put(out, frame_k_); bin::put(out, frame_c_); bin::put(out, actuator_);
  bin::put(out, static_cast<std::uint64_t>(offsets_.size()));
  for (std::size_t a = 0; a < offsets_.size(); ++a) {
    bin::put_array(out, offsets_[a]);
    bin::put_array(out, rates_[a]);
  }
}

void RigidBody::load(std::istream& in) {
  std::string name;
  bin::get_string(in, name);
  if (name != name_) throw InputError("it holds rigid body '" + name + "' where this run has '" + name_ + "'");
  bin::get(in, position_); bin::get(in, start_); bin::get(in, velocity_); bin::get(in, omega_);
  bin::get(in, rotation_); bin::get(in, prescribed_); bin::get(in, applied_); bin::get(in, mode_);
  for (DofMode m : mode_)
    if (static_cast<int>(m) < static_cast<int>(DofMode::prescribed) || static_cast<int>(m) > static_cast<int>(DofMode::spring))
      throw InputError("rigid body '" + name_ + "': unknown degree-of-freedom mode in the checkpoint");
  bin::get(in, servo_); bin::get(in, force_); bin::get(in, moment_); bin::get(in, stiffness_);
  bin::get(in, damping_); bin::get(in, integral_);
  bin::get(in, spring_k_); bin::get(in, spring_c_); bin::get(in, angle_);
  bin::get(in, tspring_k_); bin::get(in, tspring_c_);
  bin::get(in, frame_k_); bin::get(in, frame_c_); bin::get(in, actuator_);
  std::uint64_t n = 0;
  bin::get(in, n);
  if (n != offsets_.size())
    throw InputError("rigid body '" + name_ + "': it carries " + std::to_string(n) + " walls, this run " +
                     std::to_string(offsets_.size()));
  for (std::size_t a = 0; a < offsets_.size(); ++a) {
    bin::get_array(in, offsets_[a]);
    bin::get_array(in, rates_[a]);
    if ((!offsets_[a].empty() && offsets_[a].size() != body_vertices_[a].size()) || rates_[a].size() != offsets_[a].size())
      throw InputError("rigid body '" + name_ + "': checkpoint deformation size differs");
  }
}

}  // namespace dem
