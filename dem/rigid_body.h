#pragma once
// A rigid body that carries walls (and fixed "glued" particles): the top cap, or the moving
// lower half of the shear box. Six degrees of freedom; each is prescribed (a set velocity,
// zero to hold it), free (driven by the particle loads and an applied load), held by a
// spring with viscous damping (a tilting top cap on a compliant mounting, a box half held
// by a compliant load cell), or, for translations, under servo control to a target force,
// either directly or through a spring in series (a compliant loading frame).
#include <array>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "dem/particles.h"
#include "dem/vec3.h"
#include "dem/walls.h"

namespace dem {

class Simulation;

// The load the time step hands a body at its body-update phase (Simulation::body_load): the
// particles' force on the body and its moment about the body's reference point, from its
// walls' loads and its glued particles' contact forces (gravity taken out), summed over the
// processes; and the sums of its walls' contact stiffness and damping (the servo's gain).
struct BodyLoad {
  Vec3 force;             // (N)
  Vec3 moment;            // (N m)
  double stiffness = 0.0;  // (N/m)
  double damping = 0.0;    // (N s/m)
};

// What a body moves, as the step hands it (Simulation::body_links): the simulation's walls,
// indexed as by attach_wall, its particles (the glued ones follow the body) and the step.
struct BodyLinks {
  std::vector<std::unique_ptr<Wall>>& walls;
  ParticleData& particles;
  double dt;
};

enum class DofMode { prescribed, free, servo, spring };

struct ServoSettings {
  double target_force = 0.0;  // target of the particles' force on the body along the axis (N)
  double gain_factor = 0.3;   // fraction of the force error corrected per step (-), in (0, 1)
  double max_speed = 0.05;    // speed limit (m/s)
  // Integral action: the error summed over steps, divided by this many steps, is added to the
  // error, so that a body that must keep moving (a dilating specimen) holds the target on
  // average (0: proportional only).
  double integral_steps = 2000.0;
};

class RigidBody {
 public:
  // reference: point the torque and rotation refer to (e.g. the centre of the cap face).
  // mass (kg) and inertia (kg m2, principal, about reference) matter only for free DOFs.
  RigidBody(std::string name, const Vec3& reference, double mass, const Vec3& inertia);

  const std::string& name() const { return name_; }
  // Attaches wall k of the simulation, w; mesh walls follow translation and rotation, plane
  // and cylinder walls translation only.
  void attach_wall(std::size_t k, const Wall& w);
  void attach_wall(const Simulation& sim, std::size_t k);  // w = sim.wall(k)
  // Attaches the particles whose `fixed` tag equals tag (glued balls); they move with the body.
  void attach_particles(std::uint8_t tag) { particle_tag_ = tag; }
  // The simulation's indices of the attached walls, in the order attached, and the tag of
  // the glued particles (0: none): what the step sums the body's load from.
  const std::vector<std::size_t>& walls() const { return walls_; }
  std::uint8_t particle_tag() const { return particle_tag_; }
  // Deformation of attached mesh wall k (the index of attach_wall's call order): vertex
  // offsets from the rigid shape and their rates, in body coordinates. Vertex positions are
  // position + R (rigid + offset); the offsets advance by rate * dt each step. Used by the
  // compliant boundary coupling (the FE surface displacement of a plate carried by the body).
  // The wall velocity given to the contact law is the rigid motion's only (see rigid_body.cc).
  void set_deformation(std::size_t k, std::vector<Vec3> offsets, std::vector<Vec3> rates);
  const std::vector<Vec3>& deformation(std::size_t k) const { return offsets_.at(k); }
  const std::vector<Vec3>& deformation_rate(std::size_t k) const { return rates_.at(k); }
  // Rigid-shape vertex positions of attached mesh wall k in body coordinates.
  const std::vector<Vec3>& body_vertices(std::size_t k) const { return body_vertices_.at(k); }

  // DOF k: 0..2 translation along x, y, z; 3..5 rotation about x, y, z (body reference).
  void set_prescribed(int k, double velocity);
  void set_free(int k, double applied_load);  // applied force (N) or moment (N m)
  // Starts a servo loop (with an empty integral).
  void set_servo(int k, const ServoSettings& s);
  // Rotation k (3..5) resists its angle with moment -stiffness * angle - damping * rate
  // (N m / rad, N m s / rad), translation k (0..2) its displacement since construction with
  // force -stiffness * u - damping * velocity (N/m, N s/m), besides the particles' load and
  // the applied load (set_applied); needs a positive inertia / mass. The spring and dashpot
  // are integrated implicitly (stable for any stiffness and damping).
  void set_spring(int k, double stiffness, double damping);
  // Applied load of a free or spring DOF (N or N m), e.g. the load another body hands on.
  void set_applied(int k, double load) { applied_.at(k) = load; }
  // Puts a spring (N/m) and a dashpot (N s/m) in series between the servo of translation k and
  // the body (a compliant loading frame): the servo then moves an actuator so that the spring
  // force stiffness (x - x_a) holds the target force, and the DOF moves under the particles'
  // load, the applied load and the spring and dashpot (the dashpot on the velocity relative to
  // the actuator), integrated implicitly. Stiffness 0: the servo moves the body directly.
  // Needs a positive mass. The actuator is placed with set_actuator.
  void set_servo_frame(int k, double stiffness, double damping);
  double servo_frame_stiffness(int k) const { return frame_k_.at(k); }
  // Actuator position x_a of translation k (m, world coordinates), and the spring force
  // stiffness (x - x_a) the load cell of the frame reads (N).
  double actuator(int k) const { return actuator_.at(k); }
  void set_actuator(int k, double position) { actuator_.at(k) = position; }
  double frame_force(int k) const;
  // Prescribes DOF k at velocity v from the coming step on (the current velocity too, handed
  // to the walls at once): a DOF that follows another body's motion.
  void drive(int k, double velocity, const BodyLinks& to);
  void drive(Simulation& sim, int k, double velocity);  // to = sim.body_links()
  // Sets position and velocity of the reference point without touching the walls (restoring
  // the state of a body kept outside a simulation's checkpoint).
  void restore_motion(const Vec3& position, const Vec3& velocity);
  DofMode mode(int k) const { return mode_.at(k); }
  ServoSettings& servo(int k) { return servo_.at(k); }

  Vec3 position() const { return position_; }
  Vec3 velocity() const { return velocity_; }
  Vec3 angular_velocity() const { return omega_; }
  // Rotation from body to world coordinates (row-major 3x3).
  const std::array<double, 9>& rotation() const { return rotation_; }
  // Rotation angles about x, y, z since construction (rad): the time integral of the angular
  // velocity, i.e. the tilt angles of a cap while the rotations stay small.
  Vec3 angles() const { return angle_; }
  // Displacement of the reference point since construction (m).
  Vec3 displacement() const { return position_ - start_; }
  // Load of the particles on the body at the last force computation: force (N) and moment
  // about the reference point (N m), from attached walls and glued particles.
  Vec3 force() const { return force_; }
  Vec3 moment() const { return moment_; }

  // The body update, in the order the step calls them (Simulation::update_body, after each
  // force computation): advance moves the body by the step just taken (not at the start);
  // take_load records the step's load and chooses the velocities of the next step;
  // apply_kinematics hands the velocities (and, for mesh walls, the vertex positions) to the
  // attached walls and glued particles (also at start, and after a velocity is changed).
  void advance(double dt);
  void take_load(const BodyLoad& load, double dt);
  void apply_kinematics(const BodyLinks& to);
  // The three for a body that sim does not own (sim.update_body(*this, advance)), and
  // apply_kinematics with to = sim.body_links().
  void update(Simulation& sim, bool advance);
  void apply_kinematics(Simulation& sim);
  // Moves the body (and what it carries) instantly to a new reference position, at rest; the
  // neighbour list must be rebuilt then (the Simulation& form asks for it).
  void move_to(const BodyLinks& to, const Vec3& position);
  void move_to(Simulation& sim, const Vec3& position);

  // Binary state for checkpoints: motion, modes, servo loops and their integrals, springs,
  // series frame springs and actuators, deformation. load checks the name and the walls.
  void save(std::ostream& out) const;
  void load(std::istream& in);

 private:
  std::string name_;
  Vec3 position_, start_, velocity_, omega_;
  std::array<double, 9> rotation_{1, 0, 0, 0, 1, 0, 0, 0, 1};
  double mass_;
  Vec3 inertia_;
  std::array<DofMode, 6> mode_{};
  std::array<double, 6> prescribed_{};
  std::array<double, 6> applied_{};
  std::array<ServoSettings, 6> servo_{};
  std::array<double, 3> spring_k_{}, spring_c_{};  // rotational springs (N m/rad, N m s/rad)
  Vec3 angle_;                                      // integrated rotation (rad)
  std::array<double, 3> tspring_k_{}, tspring_c_{};  // translational springs (N/m, N s/m)
  std::array<double, 3> frame_k_{}, frame_c_{};      // servo series springs (N/m, N s/m)
  std::array<double, 3> actuator_{};                 // servo actuator positions (m)
  std::array<double, 3> integral_{};  // servo error sums (N)
  std::vector<std::size_t> walls_;
  std::vector<std::vector<Vec3>> body_vertices_;  // mesh vertices in body coordinates
  std::vector<std::vector<Vec3>> offsets_, rates_;  // deformation (empty: rigid)
  std::vector<Vec3> vertex_buf_, velocity_buf_;    // reused by apply_kinematics
  std::uint8_t particle_tag_ = 0;
  Vec3 force_, moment_;
  double stiffness_ = 0.0, damping_ = 0.0;

  // PI servo speed for the force error err of DOF k with the loop's resistance (N s/m).
  double servo_speed(int k, double err, double resistance);
};

}  // namespace dem
