#pragma once
// Coupling of one deal.II elastic plate (fem::ElasticPlate) to the DEM mesh wall that is its
// particle-facing surface, carried by a rigid body (docs/coupling.md).
//
// Quasi-static FE, one factorisation reused, sub-cycled: every step the contact loads on the
// wall are split over the triangle vertices with the barycentric weights of the contact
// points (dem::MeshWall::track_vertex_forces: force and moment conserved exactly) and
// summed. Every `interval` steps the mean vertex load of the interval is applied to the FE
// plate, the static displacement u_n is solved, and the DEM surface then moves linearly from
// where it is to u_n over the next interval (vertex velocities = that rate, so the contact
// law sees the surface motion). Vertex = body position + R (rigid shape + u).
// This header is deal.II-free.
#include <string>
#include <vector>

#include "dem/simulation.h"
#include "fem/elastic_plate.h"

namespace coupling {

class PlateCoupling {
 public:
  // plate: the FE body whose surface() is the mesh of wall `wall` of sim, attached to body
  // `body` as its attached wall number `attach_index`. flipped: the plate frame is turned by
  // pi about x relative to the body frame (a cap plate facing down, dem::place_plate).
  PlateCoupling(fem::ElasticPlate& plate, dem::Simulation& sim, std::size_t wall, std::size_t body,
                std::size_t attach_index, bool flipped, int interval);

  // Call once per DEM step after the body update (a hook of dem::StepPhase::coupling).
  // Returns true when this step was a coupling step (an FE solve).
  bool step(dem::Simulation& sim);

  // step() in three parts, for plates solved on different processes at the same time
  // (CompliantBoundary): accumulate() adds this step's loads and returns true on a coupling
  // step; then solve() on the process that solves this plate, and finish() on every process
  // once the plate holds the solution (ElasticPlate::set_solution_state elsewhere).
  bool accumulate(dem::Simulation& sim);
  void solve();
  void finish(dem::Simulation& sim);

  // Work done by the particles on the surface deformation (J): sum over steps of
  // sum_v f_v . du_v/dt dt, the DEM side of the interface energy balance.
  double interface_work() const { return work_; }
  // Strain energy 0.5 u.K.u of the last solve (J): the FE side.
  double strain_energy() const { return energy_; }
  // Largest surface displacement of the last solve (m), and largest |u_z| (plate frame).
  double max_displacement() const;
  double max_normal_deflection() const;
  // World-frame sums of the DEM vertex loads of the last solve and of the FE support reactions.
  dem::Vec3 last_load() const { return last_load_; }
  dem::Vec3 last_reaction() const { return last_reaction_; }
  dem::Vec3 last_load_moment() const { return last_load_moment_; }      // about the world origin
  dem::Vec3 last_reaction_moment() const { return last_reaction_moment_; }
  std::size_t n_solves() const { return n_solves_; }
  std::size_t n_refined() const { return n_refined_; }  // solves that needed iterative refinement
  double solve_seconds() const { return solve_seconds_; }
  int interval() const { return interval_; }
  bool flipped() const { return flipped_; }
  std::size_t body() const { return body_; }
  // World transform of the plate frame (for output): x_world = R x_plate + t.
  std::array<double, 9> plate_rotation(const dem::Simulation& sim) const;
  dem::Vec3 plate_translation(const dem::Simulation& sim) const;
  fem::ElasticPlate& plate() { return plate_; }

  std::string save_state() const;
  void load_state(std::istream& in);

 private:

  fem::ElasticPlate& plate_;
  const dem::MeshWall* mesh_wall_;  // the wall of index wall_, checked in the constructor
  std::size_t wall_, body_, attach_;
  bool flipped_;
  int interval_, count_ = 0;
  std::vector<dem::Vec3> load_sum_;  // world frame, summed over the interval
  std::vector<dem::Vec3> last_f_;    // plate frame, the load of the last solve
  std::vector<dem::Vec3> pending_f_;  // plate frame, the load of this coupling step's solve
  dem::Vec3 last_load_, last_reaction_, last_load_moment_, last_reaction_moment_;
  double work_ = 0.0, energy_ = 0.0, solve_seconds_ = 0.0;
  std::size_t n_solves_ = 0, n_refined_ = 0;
};

}  // namespace coupling
