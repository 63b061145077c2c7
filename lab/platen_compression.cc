#include "lab/platen_compression.h"

#include <cmath>
#include <memory>
#include <sstream>

#include "dem/errors.h"
#include "dem/simulation.h"
#include "dem/time_step.h"

namespace dem {

namespace {

void bad(const char* entry, double v, const char* allowed) {
  std::ostringstream s;
  s << "virtual compression test: " << entry << " = " << v << " is not allowed: " << allowed;
  throw InputError(s.str());
}

}  // namespace

void PlatenCompressionConfig::validate() const {
  if (!(radius > 0.0)) bad("radius (m)", radius, "must be > 0");
  if (!(gap >= 0.0)) bad("gap (m)", gap, "must be >= 0");
  if (!(approach > 2.0 * gap)) bad("approach (m)", approach, "must exceed the two gaps");
  if (!(approach < radius)) bad("approach (m)", approach, "must be below the radius");
  if (!(speed > 0.0)) bad("platen speed (m/s)", speed, "must be > 0");
  if (record_every < 1) bad("record interval (steps)", 0, "must be >= 1");
}

std::vector<CompressionSample> run_platen_compression(const PlatenCompressionConfig& cfg) {
  cfg.validate();
  MaterialTable mt;
  const int mp = mt.add(cfg.particle);
  const int mw = mt.add(cfg.platen);
  mt.finalize();
  ParticleData p;
  p.add(0, Vec3{0.0, 0.0, 0.0}, cfg.radius, cfg.particle.density, mp);

  SimulationSettings s;
  s.gravity = Vec3{0.0, 0.0, 0.0};
  s.dt = choose_time_step(cfg.time_step, cfg.safety_factor, rayleigh_time_step(p, mt),
                          "virtual test time step");
  s.skin = 0.1 * cfg.radius;
  Simulation sim(std::move(p), std::move(mt), s);
  const double z0 = cfg.radius + cfg.gap;
  const std::size_t bottom = sim.add_wall(
      std::make_unique<PlaneWall>("bottom platen", mw, Vec3{0.0, 0.0, -z0}, Vec3{0.0, 0.0, 1.0}));
  const std::size_t top = sim.add_wall(
      std::make_unique<PlaneWall>("top platen", mw, Vec3{0.0, 0.0, z0}, Vec3{0.0, 0.0, -1.0}));
  sim.wall(bottom).set_velocity(Vec3{0.0, 0.0, cfg.speed});
  sim.wall(top).set_velocity(Vec3{0.0, 0.0, -cfg.speed});

  // Steps until the platens have travelled at least approach / 2 each.
  const double dt = sim.dt();
  const std::size_t n_steps =
      static_cast<std::size_t>(std::ceil(0.5 * cfg.approach / (cfg.speed * dt)));
  std::vector<CompressionSample> out;
  out.reserve(n_steps / cfg.record_every + 2);
  sim.setup();
  const auto sample = [&] {
    const double travel = 2.0 * cfg.speed * sim.time();  // both platens together
    // The particles push the bottom platen down (-z) and the top one up (+z).
    const double load = 0.5 * (sim.wall(top).force().z - sim.wall(bottom).force().z);
    out.push_back({travel, load});
  };
  sample();
  for (std::size_t k = 1; k <= n_steps; ++k) {
    sim.step();
    if (k % cfg.record_every == 0 || k == n_steps) sample();
  }
  sim.check_state();
  return out;
}

}  // namespace dem
