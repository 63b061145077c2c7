// The time step's phases and hook points (StepPhase, Simulation::add_hook) and the loads the
// step hands the rigid bodies (Simulation::body_load).
#include <gtest/gtest.h>

#include <vector>

#include "dem/simulation.h"

using namespace dem;

namespace {

// Name, E, nu, density, restitution, friction, rolling friction.
const Material kGrain{"grain", 1e8, 0.3, 2500, 0.5, 0.4, 0.0};

// Three spheres in a row on a floor, the middle one pressed into it.
Simulation small_simulation() {
  MaterialTable mt;
  mt.add(kGrain);
  ParticleData p;
  const double r = 1e-3;
  for (int k = 0; k < 3; ++k) p.add(k, {2.1 * r * k, 0, r - (k == 1 ? 2e-6 : 0.0)}, r, 2500, 0);
  SimulationSettings s;
  s.dt = 1e-7;
  Simulation sim(std::move(p), std::move(mt), s);
  sim.add_wall(std::make_unique<PlaneWall>("floor", 0, Vec3{0, 0, 0}, Vec3{0, 0, 1}));
  return sim;
}

}  // namespace

// Every phase's hooks run once per step, in the order of StepPhase, whatever the order in
// which they were added; hooks of one phase in the order added; add_step_hook is the
// end-of-step point; setup() runs none.
TEST(StepPhases, HooksRunInPhaseOrder) {
  Simulation sim = small_simulation();
  std::vector<int> seen;
  for (int k = static_cast<int>(kStepPhases) - 1; k >= 0; --k)
    sim.add_hook(static_cast<StepPhase>(k), [&seen, k](Simulation&) { seen.push_back(k); });
  sim.add_hook(StepPhase::coupling, [&seen](Simulation&) { seen.push_back(100); });
  sim.add_step_hook([&seen](Simulation&) { seen.push_back(200); });
  sim.setup();
  EXPECT_TRUE(seen.empty());
  sim.run(2);
  std::vector<int> expected;
  for (int step = 0; step < 2; ++step)
    for (int k = 0; k < static_cast<int>(kStepPhases); ++k) {
      expected.push_back(k);
      if (k == static_cast<int>(StepPhase::coupling)) expected.push_back(100);
      if (k == static_cast<int>(StepPhase::end_of_step)) expected.push_back(200);
    }
  EXPECT_EQ(seen, expected);
}

// What each hook point sees: the new time from the first phase on, gravity alone at force
// clear, the contact forces after the wall forces, the bodies moved at body update.
TEST(StepPhases, HookPointsSeeTheirPhasesWork) {
  Simulation sim = small_simulation();
  auto body = std::make_unique<RigidBody>("floor carrier", Vec3{}, 0.0, Vec3{});
  body->attach_wall(sim, 0);
  body->set_prescribed(2, -1e-3);
  const std::size_t b = sim.add_body(std::move(body));
  sim.setup();
  const double t0 = sim.time(), dt = sim.dt();
  double t_first = -1, fz_clear = 0, fz_walls = 0, wall_z_bodies = 1;
  sim.add_hook(StepPhase::initial_integrate, [&](Simulation& s) { t_first = s.time(); });
  sim.add_hook(StepPhase::force_clear, [&](Simulation& s) { fz_clear = s.particles().fz[1]; });
  sim.add_hook(StepPhase::wall_forces, [&](Simulation& s) { fz_walls = s.particles().fz[1]; });
  sim.add_hook(StepPhase::body_update, [&](Simulation& s) { wall_z_bodies = s.body(b).position().z; });
  sim.step();
  const auto& p = sim.particles();
  EXPECT_DOUBLE_EQ(t_first, t0 + dt);
  EXPECT_DOUBLE_EQ(fz_clear, p.mass[1] * -9.81);
  EXPECT_GT(fz_walls, 0.0);  // pushed up by the floor
  EXPECT_DOUBLE_EQ(wall_z_bodies, -1e-3 * dt);
}

// The load the step hands a body: its walls' force and moment about the body's reference
// point, and its glued particles' contact forces (gravity taken out).
TEST(StepPhases, BodyLoadSumsWallsAndGluedParticles) {
  MaterialTable mt;
  mt.add(kGrain);
  ParticleData p;
  const double r = 1e-3;
  p.add(0, {0, 0, r - 3e-6}, r, 2500, 0);     // pressed into the floor
  p.add(1, {3 * r, 0, r}, r, 2500, 0);        // overlaps the glued one
  p.add(2, {4.95 * r, 0, r}, r, 2500, 0);     // glued
  p.fixed[2] = 7;
  SimulationSettings s;
  s.dt = 1e-7;
  Simulation sim(std::move(p), std::move(mt), s);
  sim.add_wall(std::make_unique<PlaneWall>("floor", 0, Vec3{0, 0, 0}, Vec3{0, 0, 1}));
  const Vec3 ref{0.5 * r, 0, 0};
  auto body = std::make_unique<RigidBody>("carrier", ref, 0.0, Vec3{});
  body->attach_wall(sim, 0);
  body->attach_particles(7);
  const std::size_t b = sim.add_body(std::move(body));
  sim.setup();
  const BodyLoad load = sim.body_load(sim.body(b));
  const Wall& w = sim.wall(0);
  const auto& q = sim.particles();
  const Vec3 glued = q.force(2) - s.gravity * q.mass[2];
  EXPECT_GT(norm(glued), 0.0);
  const Vec3 f = w.force() + glued;
  const Vec3 m = w.torque() + cross(w.torque_reference() - ref, w.force()) +
                 cross(q.position(2) - ref, glued) + q.torque(2);
  EXPECT_LT(norm(load.force - f), 1e-12 * norm(f));
  EXPECT_LT(norm(load.moment - m), 1e-12 * norm(f) * r);
  EXPECT_DOUBLE_EQ(load.stiffness, w.contact_stiffness());
  EXPECT_DOUBLE_EQ(sim.body(b).force().z, load.force.z);  // what update_body handed it
}
