#pragma once
// Walls: infinite plane, inner cylinder and triangle mesh. Each wall has a material, may move
// with a prescribed velocity, and accumulates the force and torque the particles exert on it.
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "dem/contact_law.h"
#include "dem/contact_record.h"
#include "dem/material.h"
#include "dem/particles.h"
#include "dem/triangle_mesh.h"

namespace dem {

struct WallContactBatch;  // contacts gathered for one evaluation of the law (walls.cc)

// What a wall needs to compute its contacts in one step.
struct ForceContext {
  ParticleData& particles;
  const MaterialTable& materials;
  ContactOptions options;
  double dt = 0.0;
  std::vector<ContactForceRecord>* records = nullptr;  // filled when not null
  std::size_t n_contacts = 0;                          // wall contacts counted this step
  int wall_index = -1;                                 // wall being computed, for records
};

class Wall {
 public:
  Wall(std::string name, int material) : name_(std::move(name)), material_(material) {}
  virtual ~Wall() = default;

  const std::string& name() const { return name_; }
  int material() const { return material_; }

  void set_velocity(const Vec3& v) { velocity_ = v; }
  Vec3 velocity() const { return velocity_; }
  // Moves the wall by its prescribed velocity over dt.
  virtual void advance(double dt) { translate(velocity_ * dt); }
  virtual void translate(const Vec3& d) = 0;

  // Load exerted by the particles on the wall in the last force computation (N, N m);
  // the torque is taken about torque_reference().
  Vec3 force() const { return force_; }
  Vec3 torque() const { return torque_; }
  Vec3 torque_reference() const { return torque_ref_; }
  void set_torque_reference(const Vec3& r) { torque_ref_ = r; }
  // Sum of the contacts' normal tangent stiffnesses dF_n/d(delta) (N/m; Hertz: 3/2 k_n), an
  // upper bound of the wall's stiffness against the particles, used by servo gains.
  double contact_stiffness() const { return stiffness_; }
  // Sum of the contacts' normal damping coefficients (N s/m): the force also responds to the
  // wall's velocity, which a velocity servo must allow for.
  double contact_damping() const { return damping_; }
  virtual void reset_load() {
    force_ = torque_ = Vec3{};
    stiffness_ = damping_ = 0.0;
  }

  // Adds contact forces on particles [0, n_owned) and the reaction on this wall, with the
  // contact law of ctx.options (chosen once per call: with_contact_law, dem/contact_law.h).
  virtual void compute(ForceContext& ctx) = 0;
  // Called after each neighbour-list build; new_to_old is set when particles were re-sorted.
  virtual void rebuild(const ParticleData& p, double skin, int history_size,
                       const std::vector<std::uint32_t>* new_to_old) = 0;
  // Largest displacement of a wall point since the last rebuild (m).
  virtual double displacement_since_rebuild() const { return moved_; }
  virtual std::size_t memory_bytes() const = 0;

  // Binary state for checkpoints (geometry, motion, history); load checks the wall's name.
  virtual void save(std::ostream& out) const;
  virtual void load(std::istream& in);

  // Distributed runs (dem/domain.h). The load of the last force computation as values to be
  // summed over the processes (append_load), and set back from the sums (assign_load, which
  // returns the position after this wall's values). With detail, also what only output reads
  // (a mesh wall's per-triangle loads): a step that writes no frame leaves them partial.
  virtual void append_load(std::vector<double>& out, bool detail) const;
  virtual const double* assign_load(const double* in, bool detail);
  // The contact history of owned particle i, appended to out, so that it can move with the
  // particle to another process; unpack_history replaces the history of all n owned
  // particles from such records (records[i]: particle i's, advanced past it). The next
  // rebuild (new_to_old null) keeps it.
  virtual void pack_history(std::size_t i, std::vector<double>& out) const = 0;
  virtual void unpack_history(std::size_t n, std::vector<const double*>& records) = 0;

 protected:
  void add_load(const Vec3& point, const Vec3& force_on_wall, double stiffness, double damping) {
    force_ += force_on_wall;
    torque_ += cross(point - torque_ref_, force_on_wall);
    stiffness_ += stiffness;
    damping_ += damping;
  }
  // Accumulated |translation| since the last rebuild, for list validity.
  double moved_ = 0.0;

 private:
  std::string name_;
  int material_;
  Vec3 velocity_;
  Vec3 force_, torque_, torque_ref_;
  double stiffness_ = 0.0, damping_ = 0.0;
};

// Walls with at most one contact per particle (plane, cylinder) keep one history slot per
// particle, permuted with the particles, and a list of the particles within reach (their
// surface within the skin of the wall at the last rebuild); only those are tested.
class PrimitiveWall : public Wall {
 public:
  using Wall::Wall;
  void rebuild(const ParticleData& p, double skin, int history_size,
               const std::vector<std::uint32_t>* new_to_old) override;
  std::size_t memory_bytes() const override {
    return history_.capacity() * sizeof(double) + near_.capacity() * sizeof(std::uint32_t);
  }
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;
  void pack_history(std::size_t i, std::vector<double>& out) const override;
  void unpack_history(std::size_t n, std::vector<const double*>& records) override;
  // Distance from point x to the wall surface, positive on the particle side (m).
  virtual double surface_distance(const Vec3& x) const = 0;

 protected:
  // Queues the contact of particle i with overlap > 0, outward normal n (wall to particle),
  // contact point c and wall velocity at c (history slot i) in batch, which is evaluated
  // and applied when full and by flush_contacts.
  template <typename Law>
  void queue_contact(ForceContext& ctx, const Law& law, WallContactBatch& batch, std::size_t i,
                     double overlap, const Vec3& n, const Vec3& c, const Vec3& wall_velocity);
  template <typename Law>
  void flush_contacts(ForceContext& ctx, const Law& law, WallContactBatch& batch);
  void clear_history(std::size_t i);
  std::vector<double> history_;
  std::vector<std::uint32_t> near_;  // particles within reach, ascending
  int hsize_ = 3;
};

// Infinite plane through `point` with unit `normal` pointing to the particle side.
class PlaneWall : public PrimitiveWall {
 public:
  PlaneWall(std::string name, int material, const Vec3& point, const Vec3& normal);
  void translate(const Vec3& d) override;
  void compute(ForceContext& ctx) override;
  double surface_distance(const Vec3& x) const override { return dot(x - point_, normal_); }
  Vec3 point() const { return point_; }
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;
  Vec3 normal() const { return normal_; }

 private:
  template <typename Law>
  void compute_with(ForceContext& ctx, const Law& law);
  Vec3 point_, normal_;
};

// Inner surface of a cylinder with axis parallel to z through (cx, cy); particles inside.
// Optionally limited to z in [z_min, z_max]. The contact is treated as with a flat wall
// (R* = particle radius), as LIGGGHTS' zcylinder primitive does.
class CylinderWall : public PrimitiveWall {
 public:
  CylinderWall(std::string name, int material, double cx, double cy, double radius,
               double z_min = -1e300, double z_max = 1e300);
  void translate(const Vec3& d) override;
  void compute(ForceContext& ctx) override;
  // Radial distance to the surface (the z range is checked in compute).
  double surface_distance(const Vec3& x) const override;
  double radius() const { return radius_; }
  Vec3 axis_point() const { return {cx_, cy_, 0.0}; }
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;

 private:
  template <typename Law>
  void compute_with(ForceContext& ctx, const Law& law);
  double cx_, cy_, radius_, z_min_, z_max_;
};

// Triangle mesh wall. Contacts with faces, edges and vertices are resolved so that a
// sphere touching several triangles at one feature (a shared edge or vertex) feels one
// contact: contacts are taken nearest first, and an edge or vertex contact is dropped when
// that feature belongs to a triangle already in contact.
class MeshWall : public Wall {
 public:
  MeshWall(std::string name, int material, TriangleMesh mesh);
  const TriangleMesh& mesh() const { return mesh_; }
  void translate(const Vec3& d) override;
  // Sets vertex positions and velocities (e.g. from a deforming FE surface).
  void set_vertices(const std::vector<Vec3>& positions, const std::vector<Vec3>& velocities);
  // The same, exchanging the arrays: positions and velocities come back holding the previous
  // vertex positions and velocities (buffers for the next call, without allocating).
  void swap_vertices(std::vector<Vec3>& positions, std::vector<Vec3>& velocities);
  void advance(double dt) override;
  void compute(ForceContext& ctx) override;
  void rebuild(const ParticleData& p, double skin, int history_size,
               const std::vector<std::uint32_t>* new_to_old) override;
  double displacement_since_rebuild() const override;
  std::size_t memory_bytes() const override;
  void reset_load() override;
  // Force exerted by the particles on each triangle in the last force computation (N).
  const std::vector<Vec3>& triangle_forces() const { return tri_force_; }
  // When enabled, each contact force on the wall is also split over its triangle's three
  // vertices with the barycentric weights of the contact point: the vertex loads sum to the
  // wall force and their moment about any point equals the wall's (the weights reproduce
  // the contact point). Used to load a finite element surface that shares these vertices.
  void track_vertex_forces(bool on);
  const std::vector<Vec3>& vertex_forces() const { return vertex_force_; }
  void save(std::ostream& out) const override;
  void load(std::istream& in) override;
  void append_load(std::vector<double>& out, bool detail) const override;
  const double* assign_load(const double* in, bool detail) override;
  void pack_history(std::size_t i, std::vector<double>& out) const override;
  void unpack_history(std::size_t n, std::vector<const double*>& records) override;
  std::size_t n_candidates() const { return cand_tri_.size(); }

 private:
  template <typename Law>
  void compute_with(ForceContext& ctx, const Law& law);
  TriangleMesh mesh_;
  std::vector<Vec3> vertex_velocity_;  // empty: all vertices move with velocity()
  std::vector<Vec3> vertex_at_rebuild_;
  std::vector<Vec3> tri_force_;
  std::vector<Vec3> vertex_force_;  // empty unless tracked
  // Candidate triangles per owned particle (CSR), with contact history per candidate.
  std::vector<std::uint32_t> cand_offset_, cand_tri_;
  std::vector<double> cand_hist_;
  std::vector<std::uint8_t> cand_active_;
  // Distance filter, from the last rebuild: the particles that have candidates (ascending),
  // their positions then, and per candidate a lower bound of its distance then (m). A
  // triangle cannot touch a sphere whose centre was d0 from it while d0 exceeds the radius
  // plus the distance the sphere and the mesh's vertices moved since, so such candidates
  // are not searched: the contacts found are the same. Not kept in checkpoints; invalid
  // after a load until the next rebuild (every candidate is searched then).
  std::vector<std::uint32_t> near_;
  std::vector<Vec3> near_ref_;
  std::vector<float> cand_d0_;
  bool filter_valid_ = false;
  // The largest vertex displacement since the rebuild, cached per geometry version.
  std::uint64_t geometry_version_ = 0;
  mutable std::uint64_t moved_version_ = ~std::uint64_t{0};
  mutable double moved_cache_ = 0.0;
  int hsize_ = 3;
  bool rebuilt_once_ = false;
};

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
// region: 0 face, 1..3 vertex a/b/c, 4 edge ab, 5 edge bc, 6 edge ca. bary: weights of a, b, c.
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                               int& region, Vec3& bary);

}  // namespace dem
