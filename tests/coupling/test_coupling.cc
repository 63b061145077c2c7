// Coupling of DEM mesh walls to deal.II elastic plates (coupling/plate_coupling.h): force
// balance, rigid limit, Hertz plus FE compliance, interface energy balance.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "coupling/plate_coupling.h"
#include "lab/pour.h"
#include "dem/simulation.h"
#include "dem/time_step.h"
#include "fem/elastic_plate.h"

using namespace dem;

namespace {
constexpr double kPi = 3.14159265358979323846;

// name, E (Pa), nu, density (kg/m3), restitution, friction
Material grain_material() { return {"grain", 1e9, 0.3, 2500, 0.5, 0.3}; }
Material plate_contact_material(double e) { return {"plate", e, 0.3, 2500, 0.5, 0.3}; }

fem::PlateMeshSpec plate_spec(double diameter, double thickness, double cell) {
  fem::PlateMeshSpec s;
  s.plate.type = "N";
  s.plate.diameter = diameter;
  s.thickness = thickness;
  s.cell_size = cell;
  s.layers = 2;
  s.degree = 1;
  return s;
}

fem::ElasticMaterial fe_material(double e) {
  fem::ElasticMaterial m;
  m.name = "test";
  m.youngs_modulus = e;
  m.poisson_ratio = 0.3;
  m.density = 2500;
  return m;
}

// A bed of spheres in a ring on a plate whose particle face is the plane z = 0. The plate
// wall is the FE surface, carried by a static rigid body; with `coupled` the FE plate moves
// it. Returns after `settle` steps.
struct Bed {
  std::unique_ptr<fem::ElasticPlate> plate;
  std::unique_ptr<Simulation> sim;
  std::unique_ptr<coupling::PlateCoupling> link;
  std::size_t wall = 0, body = 0;
};

// The plate wall (the FE surface), carried by a static base body, and with `coupled` the FE
// plate coupled to it every `interval` steps.
void mount_plate(Bed& b, int material, bool coupled, int interval) {
  b.wall = b.sim->add_wall(std::make_unique<MeshWall>("plate", material, b.plate->surface()));
  auto body = std::make_unique<RigidBody>("base", Vec3{0, 0, 0}, 0.0, Vec3{});
  body->attach_wall(*b.sim, b.wall);
  b.body = b.sim->add_body(std::move(body));
  if (coupled) {
    b.link = std::make_unique<coupling::PlateCoupling>(*b.plate, *b.sim, b.wall, b.body, 0, false, interval);
    coupling::PlateCoupling* link = b.link.get();
    b.sim->add_step_hook([link](Simulation& sim) { link->step(sim); });
  }
}

Bed make_bed(double e_contact, double e_fe, bool coupled, int interval, double gravity, int n = 80) {
  Bed b;
  b.plate = std::make_unique<fem::ElasticPlate>(plate_spec(16e-3, 3e-3, 1.2e-3), fe_material(e_fe),
                                                fem::PlateSupport::back_face_fixed);
  MaterialTable mt;
  const int mg = mt.add(grain_material());
  const int mp = mt.add(plate_contact_material(e_contact));
  CloudSpec c;
  c.radii = {0.7e-3, 0.8e-3, 0.9e-3};
  c.count = n;
  c.density = 2500;
  c.material = mg;
  c.cylinder_radius = 6e-3;
  c.z_min = 0.2e-3;
  c.z_max = 12e-3;
  c.gap = 0.05e-3;
  ParticleData p = random_cloud_in_cylinder(c);
  SimulationSettings s;
  s.dt = choose_time_step(0.0, 0.2, rayleigh_time_step(p, mt), "time step");
  s.gravity = {0, 0, gravity};
  b.sim = std::make_unique<Simulation>(std::move(p), std::move(mt), s);
  mount_plate(b, mp, coupled, interval);
  b.sim->add_wall(std::make_unique<CylinderWall>("ring", mp, 0.0, 0.0, 6e-3));
  return b;
}
}  // namespace

// (b) Force balance: at every coupling step the FE support reactions balance the DEM loads
// handed to the plate, force and moment, to 1e-10 relative (exact transfer: barycentric
// vertex loads, point loads on the vertex DoFs).
TEST(Coupling, ReactionsBalanceDemWallLoads) {
  Bed b = make_bed(1e9, 1e9, true, 10, -9.81 * 50);
  double worst_f = 0.0, worst_m = 0.0, largest = 0.0;
  for (int k = 0; k < 400; ++k) {
    b.sim->run(10);
    const Vec3 load = b.link->last_load(), reaction = b.link->last_reaction();
    const double scale = norm(load);
    if (scale == 0.0) continue;
    largest = std::max(largest, scale);
    worst_f = std::max(worst_f, norm(load + reaction) / scale);
    const double mscale = std::max(norm(b.link->last_load_moment()), scale * 8e-3);
    worst_m = std::max(worst_m, norm(b.link->last_load_moment() + b.link->last_reaction_moment()) / mscale);
  }
  ASSERT_GT(largest, 1e-3) << "the bed must load the plate";
  std::printf("[ measured ] force balance: worst |load + reaction| / |load| = %.2e, moment %.2e\n", worst_f, worst_m);
  EXPECT_LT(worst_f, 1e-10);
  EXPECT_LT(worst_m, 1e-10);
  // The vertex loads of the wall sum to the wall force (the split conserves it exactly).
  const auto& w = dynamic_cast<const MeshWall&>(b.sim->wall(b.wall));
  Vec3 sum;
  for (const Vec3& f : w.vertex_forces()) sum += f;
  EXPECT_LT(norm(sum - w.force()), 1e-12 * std::max(norm(w.force()), 1e-30));
}

// (c) Rigid limit: with the FE modulus 1e6 x nominal the coupled plate reproduces the force
// history of the rigid wall (same contact material) within 1e-4 relative. The spheres fall
// side by side onto the plate and bounce without touching each other, so the two runs stay
// comparable step by step (a colliding bed would amplify round-off chaotically).
namespace {
Bed make_rain(double e_fe, bool coupled) {
  Bed b;
  b.plate = std::make_unique<fem::ElasticPlate>(plate_spec(16e-3, 3e-3, 1.2e-3), fe_material(e_fe),
                                                fem::PlateSupport::back_face_fixed);
  MaterialTable mt;
  const int mg = mt.add(grain_material());
  const int mp = mt.add(plate_contact_material(1e9));
  ParticleData p;
  int id = 0;
  for (int i = -2; i <= 2; ++i)
    for (int j = -2; j <= 2; ++j) {
      const double z = 0.8e-3 + 0.02e-3 * ((id + 1) % 7);
      p.add(id++, {2.5e-3 * i + 0.1e-3 * j, 2.5e-3 * j, z}, 0.8e-3, 2500, mg);
    }
  SimulationSettings s;
  s.dt = 0.2 * rayleigh_time_step(p, mt);
  s.gravity = {0, 0, -9.81 * 200};
  b.sim = std::make_unique<Simulation>(std::move(p), std::move(mt), s);
  mount_plate(b, mp, coupled, 10);
  return b;
}
}  // namespace

TEST(Coupling, StiffPlateReproducesRigidWall) {
  const double e_nominal = 1e9;
  Bed rigid = make_rain(e_nominal, false);
  Bed stiff = make_rain(1e6 * e_nominal, true);
  Bed soft = make_rain(e_nominal, true);  // the nominal plate does change the history
  double worst = 0.0, worst_soft = 0.0, peak = 0.0;
  for (int k = 0; k < 4000; ++k) {
    rigid.sim->run(1);
    stiff.sim->run(1);
    soft.sim->run(1);
    const double fr = rigid.sim->wall(rigid.wall).force().z;
    peak = std::max(peak, std::fabs(fr));
    worst = std::max(worst, std::fabs(stiff.sim->wall(stiff.wall).force().z - fr));
    worst_soft = std::max(worst_soft, std::fabs(soft.sim->wall(soft.wall).force().z - fr));
  }
  ASSERT_GT(peak, 0.0);
  std::printf("[ measured ] rigid limit: largest force difference %.2e of the peak %.3e N "
              "(nominal-modulus plate: %.2e)\n", worst / peak, peak, worst_soft / peak);
  EXPECT_LT(worst / peak, 1e-4);
  EXPECT_GT(worst_soft / peak, 1e-3) << "the check must be able to see a compliant plate";
  EXPECT_GT(stiff.link->n_solves(), 300u);
}

// (d) A sphere resting on a thick compliant block under a load F (here its weight under a
// raised gravity) sinks by the Hertz approach with the combined E* of sphere and block plus
// the FE compliance of the block at the contact (a static solve of the same vertex loads):
// within 5 %.
TEST(Coupling, SphereOnBlockFollowsHertzPlusFeCompliance) {
  const double e_block = 2e9, nu = 0.3, r = 2e-3;
  fem::PlateMeshSpec spec = plate_spec(20e-3, 10e-3, 1.5e-3);
  spec.layers = 4;
  fem::ElasticPlate block(spec, fe_material(e_block), fem::PlateSupport::back_face_fixed);
  MaterialTable mt;
  Material sphere = grain_material();
  sphere.youngs_modulus = 2e11;
  sphere.density = 7800;
  sphere.restitution = 0.2;
  const int ms = mt.add(sphere);
  Material bm = plate_contact_material(e_block);
  bm.restitution = 0.2;
  const int mb = mt.add(bm);
  ParticleData p;
  // Off the vertices (a face contact inside one cell), slightly above the face.
  p.add(0, {0.31e-3, 0.17e-3, r + 1e-6}, r, 7800, ms);
  SimulationSettings s;
  s.dt = 0.2 * rayleigh_time_step(p, mt);
  const double mass = 7800 * 4.0 / 3.0 * kPi * r * r * r;
  const double force = 5.0;  // N
  s.gravity = {0, 0, -force / mass};
  Simulation sim(std::move(p), std::move(mt), s);
  const std::size_t w = sim.add_wall(std::make_unique<MeshWall>("block", mb, block.surface()));
  auto body = std::make_unique<RigidBody>("base", Vec3{0, 0, 0}, 0.0, Vec3{});
  body->attach_wall(sim, w);
  const std::size_t bi = sim.add_body(std::move(body));
  coupling::PlateCoupling link(block, sim, w, bi, 0, false, 5);
  sim.add_step_hook([&link](Simulation& x) { link.step(x); });
  sim.run(20000);  // settle on the block
  double z = 0.0;
  const int n = 2000;
  for (int k = 0; k < n; ++k) {
    sim.run(1);
    z += sim.particles().z[0] / n;
  }
  const double approach = r - z;  // sphere centre below its untouched position
  // Hertz: F = 4/3 E* sqrt(R) delta^(3/2).
  const double e_star = 1.0 / ((1 - nu * nu) / 2e11 + (1 - nu * nu) / e_block);
  const double delta = std::pow(3.0 * force / (4.0 * e_star * std::sqrt(r)), 2.0 / 3.0);
  // FE compliance at the contact: the plate's static response to the same vertex loads, read at
  // the contact point (the surface point below the sphere centre).
  const Vec3 contact{sim.particles().x[0], sim.particles().y[0], 0.0};
  const double u_fe = -block.displacement_at({contact.x, contact.y, -1e-9}).z;
  const double expected = delta + u_fe;
  std::printf("[ measured ] sphere on block: approach %.4e m, Hertz %.4e + FE %.4e = %.4e m (%.2f %%)\n",
              approach, delta, u_fe, expected, 100.0 * (approach / expected - 1.0));
  EXPECT_GT(u_fe, 0.05 * delta) << "the block's compliance must matter in this check";
  EXPECT_NEAR(approach, expected, 0.05 * expected);
}

// (e) Interface energy balance over a load-unload cycle of a bed pressed by a piston onto the
// plate: the work of the contact loads on the surface deformation against the FE strain
// energy, both counted from the start of the cycle. After unloading the plate is back to the
// starting load, so work minus stored energy is the interface error of the cycle; it must
// stay under 1 % of the largest work at the default ratio (10) and below.
TEST(Coupling, InterfaceEnergyBalanceOverLoadUnloadCycle) {
  std::printf("[ measured ] interval  max work (J)  end work (J)  end energy (J)  |W - E| / W_max\n");
  std::vector<double> errors;
  for (int interval : {5, 10, 20}) {
    Bed b = make_bed(1e9, 1e9, true, interval, -9.81 * 50, 60);
    b.sim->run(12000);  // settle
    double top = 0.0;
    const ParticleData& p = b.sim->particles();
    for (std::size_t i = 0; i < p.size(); ++i) top = std::max(top, p.z[i] + p.radius[i]);
    const std::size_t piston = b.sim->add_wall(std::make_unique<PlaneWall>("piston", 1, Vec3{0, 0, top + 0.05e-3}, Vec3{0, 0, -1}));
    auto pb = std::make_unique<RigidBody>("piston", Vec3{0, 0, top + 0.05e-3}, 0.0, Vec3{});
    pb->attach_wall(*b.sim, piston);
    ServoSettings servo;
    servo.target_force = 0.05;
    servo.max_speed = 0.05;
    pb->set_servo(2, servo);
    const std::size_t k = b.sim->add_body(std::move(pb));
    // Piston down onto the bed (at most 1.2 mm at the servo's speed limit), held at 0.05 N.
    b.sim->body(k).servo(2).target_force = 0.05;
    b.sim->run(20000);
    double f_hold = 0.0;
    for (int s = 0; s < 2000; s += 100) {
      b.sim->run(100);
      f_hold += b.sim->body(k).force().z / 20;
    }
    ASSERT_NEAR(f_hold, 0.05, 0.025) << "the piston must rest on the bed";
    // Preload to 3 N and back to 1 N (the bed jams and rearranges here, once), so that the
    // measured cycle 1 -> 2.5 -> 1 N stays below the largest past load and is close to elastic.
    auto ramp_to = [&](double from, double to, int steps) {
      for (int s = 0; s < steps; s += 50) {
        b.sim->body(k).servo(2).target_force = from + (to - from) * (s + 50) / steps;
        b.sim->run(50);
      }
    };
    ramp_to(0.05, 3.0, 8000);
    ramp_to(3.0, 1.0, 5000);
    b.sim->run(5000);
    const double w0 = b.link->interface_work(), e0 = b.link->strain_energy();
    // The cycle: the piston force rises linearly to 2.5 N (15 times the bed's weight) and falls back.
    double w_max = 0.0;
    const int ramp = 8000;
    const double f_min = 1.0, f_max = 2.5;
    for (int s = 0; s <= 2 * ramp; s += 50) {
      const double f = f_min + (f_max - f_min) * (s <= ramp ? s : 2 * ramp - s) / ramp;
      b.sim->body(k).servo(2).target_force = f;
      b.sim->run(50);
      w_max = std::max(w_max, b.link->interface_work() - w0);
    }
    b.sim->run(3000);  // rest at the starting load
    const double w_end = b.link->interface_work() - w0;
    const double e_end = b.link->strain_energy() - e0;
    const double err = std::fabs(w_end - e_end) / w_max;
    errors.push_back(err);
    std::printf("[ measured ] %8d  %12.4e  %12.4e  %14.4e  %.3e\n", interval, w_max, w_end, e_end, err);
    EXPECT_GT(w_max, 0.0);
    if (interval <= 10) {
      EXPECT_LT(err, 0.01) << "interval " << interval;
    }
  }
  EXPECT_LT(errors.front(), errors.back()) << "the interface error grows with the sub-cycling ratio";
}
