// The phases of a direct shear run (lab/direct_shear.h): pour, consolidation under the cap,
// shear; the step loop that drives them with its output, checkpoints and progress.
#include <algorithm>
#include <cmath>
#include <ostream>

#include "lab/direct_shear.h"
#include "lab/direct_shear_detail.h"
#include "lab/direct_shear_output.h"
#include "io/number_format.h"

namespace dem {

using direct_shear_detail::require;

namespace {
constexpr std::size_t kChunk = 1000;  // steps between the loop's pauses outside the shear
const std::vector<std::string> kPhaseNames = {"pour", "consolidation", "shear"};
}  // namespace

// The collaborators of one call of run().
struct DirectShear::Run {
  Run(DirectShear& t, const std::string& f, const OutputParameters& out, double minutes, std::ostream& l)
      : folder(f), ckpt(f + "/checkpoint.ckpt"), output(t, f, out, t.add_on_.get()),
        schedule(minutes, t.checkpoint_hook_), progress(l, out.progress_interval, 0.0), log(l) {}
  void checkpoint(const DirectShear& t, const std::string& path) {
    output.flush();
    const DemOutputState os = output.state();
    t.save_checkpoint(path, &os);
  }
  std::string folder, ckpt;
  DirectShearOutput output;
  CheckpointSchedule schedule;
  ProgressReporter progress;
  std::ostream& log;
  std::size_t steps = kChunk;  // of the present pass of the loop
  bool want_row = false, want_frame = false;
};

bool DirectShear::run(const std::string& folder, const OutputParameters& out, double checkpoint_minutes,
                      const std::function<bool()>& stop, std::ostream& log, bool restarted) {
  Simulation& sim = *sim_;
  Run r(*this, folder, out, checkpoint_minutes, log);
  begin_run(r, restarted);
  r.progress.begin_phase(static_cast<std::size_t>(state_.phase), sim.step_count());
  while (state_.phase != kPhaseDone) {
    // Distributed: a stop (a signal, a testing point) or a checkpoint that any process sees
    // is taken by all at the same step.
    double when[2] = {stop && stop() ? 1.0 : 0.0, 0.0};
    if (when[0] == 0.0 || sim.domain().distributed()) when[1] = r.schedule.due() ? 1.0 : 0.0;
    sim.domain().sum(when, 2);
    if (when[0] > 0.0) {
      r.checkpoint(*this, r.ckpt);
      log << "direct_shear: stopped at t = " << sim.time() << " s; checkpoint " << r.ckpt
          << " (continue with --restart)" << std::endl;
      return false;
    }
    if (when[1] > 0.0) r.checkpoint(*this, r.ckpt);
    const int phase = state_.phase;
    advance(r, plan_steps(r));
    if (phase == kPhasePour) pour_step(r);
    else if (phase == kPhaseConsolidate) consolidation_step(r);
    else shear_step(r);
    if (state_.phase != phase) r.progress.begin_phase(static_cast<std::size_t>(state_.phase), sim.step_count());
    report_progress(r);
  }
  r.output.flush();
  r.checkpoint(*this, r.ckpt);
  if (cfg_.write_data_end) write_specimen_data(folder + "/sheared.data");
  log << "direct_shear: wall time" << (restarted ? " of this restart" : "") << r.progress.phase_times(kPhaseNames)
      << std::endl;
  if (sim.domain().distributed())
    log << "direct_shear: " << sim.domain().size() << " ranks; rank 0 spent " << sim.domain().communication_seconds()
        << " s in communication (waiting for the others included), " << sim.domain().n_collectives()
        << " collective operations, " << sim.domain().n_recuts() << " re-cuts of the boxes" << std::endl;
  return true;
}

void DirectShear::begin_run(Run& r, bool restarted) {
  Simulation& sim = *sim_;
  if (restarted) {
    // Nothing here touches the trajectory.
    r.output.resume(has_output_state_ ? &output_state_ : nullptr, state_.phase >= kPhaseShear);
    return;
  }
  if (cfg_.preparation_friction >= 0.0 && state_.phase == kPhasePour && sim.step_count() == 0)
    sim.set_pair_friction(m_particle_, m_particle_, cfg_.preparation_friction);
  if (sim.step_count() == 0) {
    // A specimen from a data file is consolidated at once unless it is to settle first.
    if (!cfg_.specimen_data.empty() && !cfg_.specimen_settle && state_.phase == kPhasePour) start_consolidation(r.log);
    sim.setup();
    r.output.frames().after_step(sim, true);
  }
}

// Steps of the next pass: a chunk, or while shearing up to the next row, frame or the end.
std::size_t DirectShear::plan_steps(Run& r) const {
  r.want_row = r.want_frame = false;
  if (state_.phase != kPhaseShear) return kChunk;
  const double dt = sim_->dt();
  const double disp = shear_displacement();
  const double next = std::min({state_.next_record, state_.next_frame, cfg_.shear_displacement});
  const double steps = std::ceil((next - disp) / (cfg_.shear_velocity * dt) - 1e-9);
  const std::size_t n = static_cast<std::size_t>(std::max(1.0, std::min(steps, static_cast<double>(kChunk))));
  const double after = disp + n * cfg_.shear_velocity * dt;
  r.want_row = after >= state_.next_record - 1e-12 || after >= cfg_.shear_displacement - 1e-12;
  r.want_frame = after >= state_.next_frame - 1e-12;
  return n;
}

void DirectShear::advance(Run& r, std::size_t n) {
  Simulation& sim = *sim_;
  r.steps = n;
  if (n > 1) sim.run(n - 1);
  if (r.want_row || r.want_frame) sim.request_contact_records();
  if (state_.phase != kPhaseShear) r.output.frames().before_step(sim);
  sim.step();
  sim.check_state();
  if (state_.phase != kPhaseShear) r.output.frames().after_step(sim);
}

void DirectShear::pour_step(Run& r) {
  const Simulation& sim = *sim_;
  if (sim.step_count() % (10 * kChunk) < kChunk) check_containment();
  const double ke = sim.kinetic_energy() / std::max<std::size_t>(n_mobile_, 1);
  const double t = sim.time() - state_.phase_start_time;
  if ((t > 0.02 && ke < cfg_.settle_kinetic_energy && top_particle_rests()) || t > cfg_.settle_time_max) {
    if (t > cfg_.settle_time_max)
      r.log << "direct_shear: warning: not settled after Preparation/settle time max = " << cfg_.settle_time_max
            << " s (kinetic energy " << ke << " J per particle)" << std::endl;
    start_consolidation(r.log);
  }
}

void DirectShear::consolidation_step(Run& r) {
  const Simulation& sim = *sim_;
  check_containment();
  if (cfg_.spin_time > 0.0 && sim.time() - state_.phase_start_time < cfg_.spin_time) spin_layers();
  const double err = std::fabs(normal_stress() / cfg_.normal_stress - 1.0);
  const double t = sim.time() - state_.phase_start_time;
  const double ke = sim.kinetic_energy() / std::max<std::size_t>(n_mobile_, 1);
  const bool dense = cfg_.target_void_ratio <= 0.0 || void_ratio() <= cfg_.target_void_ratio;
  // The time allowed: consolidation time + spin time + settle time max. A cap that came to bear
  // on the specimen (a tenth of the target stress) but is still below half the target when that
  // time is up (it started high above a bed still settling, as under a tall cloud at full size)
  // gets as long again from the moment it bore, instead of failing; any other consolidation ends
  // as before.
  if (state_.bear_time < 0.0 && normal_stress() >= 0.1 * cfg_.normal_stress) state_.bear_time = t;
  const double allowed = cfg_.consolidation_time + cfg_.spin_time + cfg_.settle_time_max;
  if (state_.consolidation_limit <= 0.0) state_.consolidation_limit = allowed;
  if (t > state_.consolidation_limit && state_.consolidation_limit == allowed && state_.bear_time >= 0.0 &&
      normal_stress() < 0.5 * cfg_.normal_stress) {
    state_.consolidation_limit = state_.bear_time + allowed;
    r.log << "direct_shear: the cap bore on the specimen only " << state_.bear_time << " s into the consolidation and "
          << "is at sigma_n = " << normal_stress() * 1e-3 << " kPa when its time is up; consolidating up to "
          << state_.consolidation_limit << " s" << std::endl;
  }
  const double t_max = state_.consolidation_limit;
  if (t > t_max && !dense)
    throw SimulationError("the target void ratio " + std::to_string(cfg_.target_void_ratio) +
                          " was not reached: e = " + std::to_string(void_ratio()) +
                          " after consolidation (lower Preparation/preparation friction or raise the target)");
  const bool spun = t > cfg_.spin_time;
  if (!((t > cfg_.consolidation_time && spun && err < 0.02 && ke < 10.0 * cfg_.settle_kinetic_energy && dense) ||
        t > t_max))
    return;
  // A cap that has not come to bear on the specimen leaves nothing to shear under a normal
  // stress: refused (below half the target) rather than sheared.
  if (normal_stress() < 0.5 * cfg_.normal_stress)
    throw SimulationError("consolidation ended at sigma_n = " + format_fixed(normal_stress() * 1e-3, 3) +
                          " kPa, below half of Preparation/normal stress = " + format_fixed(cfg_.normal_stress * 1e-3, 3) +
                          " kPa (void ratio " + format_fixed(void_ratio(), 3) +
                          "): the cap did not load the specimen; raise Preparation/settle time max or servo max speed");
  if (err >= 0.02)
    r.log << "direct_shear: warning: consolidation time ran out at sigma_n = " << normal_stress() * 1e-3
          << " kPa (target " << cfg_.normal_stress * 1e-3 << " kPa); raise Preparation/settle time max or servo max speed"
          << std::endl;
  end_consolidation(r);
}

// Layered spin (Kittu, Ch. 4), imposed at the end of every chunk of steps.
void DirectShear::spin_layers() {
  ParticleData& q = sim_->particles();
  const double h = cap_height() - z_bottom_face_;
  for (std::size_t i = 0; i < q.n_owned(); ++i) {
    if (q.fixed[i]) continue;
    const int layer = std::clamp(static_cast<int>(3.0 * (q.z[i] - z_bottom_face_) / h), 0, 2);
    q.set_omega(i, {layer == 0 ? cfg_.spin_rate : 0.0, layer == 1 ? cfg_.spin_rate : 0.0,
                    layer == 2 ? cfg_.spin_rate : 0.0});
  }
}

// The specimen is consolidated: it is saved (specimen.ckpt, specimen.data), the shear starts
// and its first row and frame are written.
void DirectShear::end_consolidation(Run& r) {
  Simulation& sim = *sim_;
  if (cfg_.preparation_friction >= 0.0 && cfg_.preparation_friction_until == "shear") {
    sim.set_pair_friction(m_particle_, m_particle_, cfg_.particle.friction);
    r.log << "direct_shear: particle friction restored to " << cfg_.particle.friction << " for the shear (consolidated with "
          << cfg_.preparation_friction << ")" << std::endl;
  }
  save_checkpoint(r.folder + "/specimen.ckpt");
  if (cfg_.write_data_consolidated) write_specimen_data(r.folder + "/specimen.data");
  start_shear(r.log);
  profile_reference_ = positions_by_id(sim.gather_particles());  // distributed: on rank 0
  r.output.start_table();
  sim.request_contact_records();
  sim.step();
  r.output.record();
  state_.next_record = cfg_.record_interval;
  r.output.frames().write_frame(sim);
  state_.next_frame = cfg_.frame_interval;
}

void DirectShear::shear_step(Run& r) {
  const double disp = shear_displacement();
  if (r.want_row) {
    check_containment();
    r.output.record();
    while (state_.next_record <= disp + 1e-12) state_.next_record += cfg_.record_interval;
  }
  if (r.want_frame) {
    r.output.frames().write_frame(*sim_);
    while (state_.next_frame <= disp + 1e-12) state_.next_frame += cfg_.frame_interval;
  }
  while (state_.next_profile < cfg_.profile_at.size() && disp >= cfg_.profile_at[state_.next_profile] - 1e-12)
    r.output.write_profile(state_.next_profile++);
  if (disp >= cfg_.shear_displacement - 1e-12) state_.phase = kPhaseDone;
}

// "  shear  t = ... s  step N  R steps/s  37.5 % of the shear  ETA 0:01:23", or with the
// normal stress before the shear.
void DirectShear::report_progress(Run& r) const {
  if (state_.phase == kPhaseDone) return;
  const double dt = sim_->dt();
  r.progress.phase_line(kPhaseNames[static_cast<std::size_t>(state_.phase)], sim_->time(), sim_->step_count(),
                        [&](double rate) {
                          if (state_.phase != kPhaseShear)
                            return "  sigma_n " + format_fixed(normal_stress() * 1e-3, 3) + " kPa";
                          const double left = cfg_.shear_displacement - shear_displacement();
                          return "  " + format_fixed(100.0 * shear_displacement() / cfg_.shear_displacement, 1) +
                                 " % of the shear  ETA " +
                                 ProgressReporter::clock(left / (cfg_.shear_velocity * dt) / std::max(rate, 1e-9));
                        });
}

void DirectShear::start_consolidation(std::ostream& log) {
  Simulation& sim = *sim_;
  const ParticleData& p = sim.particles();
  if (cfg_.preparation_friction >= 0.0 && cfg_.preparation_friction_until == "cap")
    sim.set_pair_friction(m_particle_, m_particle_, cfg_.particle.friction);
  double top = 0.0;
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    if (!p.fixed[i]) top = std::max(top, p.z[i] + p.radius[i]);
  top = sim.domain().max(top);
  RigidBody& cap = sim.body(b_cap_);
  const double proj = projection_height([&] { PlateSpec s = cfg_.plate_defaults; s.type = cfg_.top_plate; return s; }());
  cap.move_to(sim, {0, 0, top + proj + 0.25 * d_max_});
  ServoSettings servo;
  servo.target_force = cfg_.normal_stress * area_;
  servo.gain_factor = cfg_.servo_gain;
  servo.max_speed = cfg_.servo_max_speed;
  cap.set_servo(2, servo);
  set_cap_tilt();
  state_.phase = kPhaseConsolidate;
  state_.phase_start_time = sim.time();
  state_.bear_time = -1.0;
  state_.consolidation_limit = 0.0;
  if (sim.step_count() == 0)
    log << "direct_shear: specimen of " << n_mobile_ << " spheres from " << cfg_.specimen_data << "; cap lowered onto the bed top at "
        << top * 1e3 << " mm, servo to " << cfg_.normal_stress * 1e-3 << " kPa" << std::endl;
  else
    log << "direct_shear: poured and settled at t = " << sim.time() << " s; cap lowered onto the bed top at "
      << top * 1e3 << " mm, servo to " << cfg_.normal_stress * 1e-3 << " kPa" << std::endl;
}

void DirectShear::start_shear(std::ostream& log) {
  Simulation& sim = *sim_;
  state_.phase = kPhaseShear;
  state_.phase_start_time = sim.time();
  state_.shear_start_x = sim.body(b_lower_).position().x;
  state_.cap_start_z = cap_height();
  state_.initial_void_ratio = void_ratio();
  state_.next_record = 0.0;
  state_.next_frame = 0.0;
  sim.body(b_lower_).set_prescribed(0, cfg_.shear_velocity);
  sim.body(b_lower_).apply_kinematics(sim);
  start_frame();
  log << "direct_shear: consolidated at " << normal_stress() * 1e-3 << " kPa, void ratio "
      << state_.initial_void_ratio << "; shearing at " << cfg_.shear_velocity << " m/s to "
      << cfg_.shear_displacement * 1e3 << " mm" << std::endl;
  if (cfg_.ring_lateral_stiffness > 0.0 || cfg_.frame_stiffness > 0.0)
    log << "direct_shear: compliant loading frame: lateral " << cfg_.ring_lateral_stiffness << " N/m, vertical "
        << cfg_.frame_stiffness << " N/m" << std::endl;
}

void DirectShear::start_frame() {
  // Both springs act from the start of shearing: during preparation the servo holds the cap
  // directly (in equilibrium a frame spring moves only the actuator, not the specimen), so one
  // specimen can be sheared with and without compliance from the same state.
  const double kl = cfg_.ring_lateral_stiffness, kv = cfg_.frame_stiffness;
  // Critical damping of a spring-mass: c = 2 sqrt(k m).
  if (kl > 0.0) upper_->set_spring(0, kl, 2.0 * std::sqrt(kl * (cfg_.upper_box_mass + cfg_.cap_mass)));
  if (kv > 0.0) {
    RigidBody& cap = sim_->body(b_cap_);
    const ServoSettings s = cap.servo(2);
    cap.set_servo(2, s);  // a new loop: the integral restarts
    cap.set_servo_frame(2, kv, 2.0 * std::sqrt(kv * cfg_.cap_mass));
    // The actuator starts where the spring carries the particles' present load (no jump):
    // k (z_cap - z_actuator) = F.
    cap.set_actuator(2, cap.position().z - cap.force().z / kv);
  }
}

void DirectShear::restore_frame() {
  if (state_.phase < kPhaseShear) return;
  const double kl = cfg_.ring_lateral_stiffness, kv = cfg_.frame_stiffness;
  require(state_.has_upper_box == (kl > 0.0),
          std::string("checkpoint: it was written ") + (kl > 0.0 ? "without" : "with") +
              " a lateral frame spring (Box/ring lateral stiffness), unlike this run");
  require(state_.has_actuator == (kv > 0.0), std::string("checkpoint: it was written ") + (kv > 0.0 ? "without" : "with") +
                                                 " a vertical frame spring (Cap/frame stiffness), unlike this run");
  // The spring-mounted upper box is the simulation's and came back with its state.
  if (kv > 0.0) {
    RigidBody& cap = sim_->body(b_cap_);
    cap.set_servo_frame(2, kv, 2.0 * std::sqrt(kv * cfg_.cap_mass));
    cap.set_actuator(2, state_.actuator_z);
  }
}

// The cap sits in the upper ring: its lateral load goes to the upper box (set before the
// bodies are updated, from the loads of the step), whose x motion it follows.
void DirectShear::load_upper_box(Simulation& sim) {
  if (state_.phase < kPhaseShear) return;
  upper_->set_applied(0, sim.body_load(sim.body(b_cap_)).force.x);
}

void DirectShear::drive_cap(Simulation& sim) {
  if (state_.phase < kPhaseShear) return;
  sim.body(b_cap_).drive(0, upper_->velocity().x, sim.body_links());
}

}  // namespace dem
