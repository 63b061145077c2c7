#include "lab/direct_shear.h"
#include "dem/constants.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "dem/binary_io.h"
#include "dem/errors.h"
#include "io/data_file.h"
#include "lab/pour.h"
#include "dem/time_step.h"

namespace dem {

namespace {
constexpr std::uint8_t kLowerTag = 1, kCapTag = 2;  // fixed-particle tags of glued balls
constexpr double kRandomCloseVoidRatio = 0.5625;  // 1/0.64 - 1
constexpr double kMinBoxOverGrain = 5.0;          // smallest box diameter / d_max accepted
constexpr int kPhasePour = 0, kPhaseConsolidate = 1, kPhaseShear = 2, kPhaseDone = 3;

void require(bool ok, const std::string& what) {
  if (!ok) throw InputError(what);
}

std::string num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

// Volume under the plate's particle-facing surface above its base plane (m3): the sum over
// the surface's facing triangles of height times projected area (the mesh is a height field).
double projection_volume(const PlateGeometry& g) {
  double v = 0.0;
  const double sign = g.facing_down ? -1.0 : 1.0;
  for (std::size_t t = 0; t < g.mesh.n_triangles(); ++t) {
    const Vec3 a = g.mesh.vertex(t, 0), b = g.mesh.vertex(t, 1), c = g.mesh.vertex(t, 2);
    const Vec3 n2 = cross(b - a, c - a);  // 2 x area x normal
    if (n2.z * sign <= 0.0) continue;
    const double h = sign * ((a.z + b.z + c.z) / 3.0 - g.base_z);
    v += h * 0.5 * std::fabs(n2.z);
  }
  if (!g.ball_centres.empty()) v += g.ball_centres.size() * 4.0 / 3.0 * kPi * std::pow(g.ball_radius, 3);
  return v;
}
}  // namespace

double overlap_area(double d, double s) {
  s = std::min(std::fabs(s), d);
  const double theta = std::acos(s / d);
  return 0.5 * d * d * (theta - std::sin(theta) * std::cos(theta));
}

std::string DirectShearState::serialise() const {
  std::ostringstream o;
  o << std::setprecision(17) << phase << ' ' << phase_start_time << ' ' << shear_start_x << ' '
    << next_record << ' ' << next_frame << ' ' << next_profile << ' ' << initial_void_ratio << ' '
    << cap_start_z;
  if (has_upper_box) o << " upper_box " << upper_box_x << ' ' << upper_box_v;
  if (has_actuator) o << " actuator " << actuator_z;
  return o.str();
}

DirectShearState DirectShearState::parse(const std::string& s) {
  DirectShearState st;
  std::istringstream in(s);
  in >> st.phase >> st.phase_start_time >> st.shear_start_x >> st.next_record >> st.next_frame >>
      st.next_profile >> st.initial_void_ratio >> st.cap_start_z;
  if (!in) throw InputError("checkpoint: the direct shear state is unreadable");
  // Optional records (absent in checkpoints of runs without loading-frame compliance); an
  // add-on's state, if any, follows them.
  std::string tag;
  while (in >> tag) {
    if (tag == "upper_box") {
      in >> st.upper_box_x >> st.upper_box_v;
      st.has_upper_box = true;
    } else if (tag == "actuator") {
      in >> st.actuator_z;
      st.has_actuator = true;
    } else {
      break;
    }
    if (!in) throw InputError("checkpoint: the direct shear state's '" + tag + "' record is unreadable");
  }
  return st;
}

const std::vector<std::string>& DirectShear::csv_columns() {
  static const std::vector<std::string> cols = {
      "step", "time_s", "shear_displacement_mm", "shear_stress_kPa", "shear_stress_corrected_kPa",
      "normal_stress_kPa", "vertical_displacement_mm", "void_ratio", "coordination_number",
      "kinetic_energy_J", "inertial_number", "cap_tilt_x_rad", "cap_tilt_y_rad"};
  return cols;
}

DirectShear::DirectShear(const DirectShearConfig& c) : cfg_(c) {
  require(cfg_.diameter > 0.0, "Box/diameter must be positive");
  require(cfg_.height > 0.0, "Box/specimen height must be positive");
  require(cfg_.ring_gap >= 0.0 && cfg_.ring_gap < 0.5 * cfg_.height,
          "Box/ring gap must be in [0, specimen height / 2)");
  require(cfg_.shear_velocity > 0.0, "Shear/velocity = " + std::to_string(cfg_.shear_velocity) +
                                         " m/s is not allowed: the lower ring moves along +x at a positive speed");
  require(cfg_.shear_displacement > 0.0 && cfg_.shear_displacement < cfg_.diameter,
          "Shear/displacement must be in (0, box diameter)");
  require(cfg_.normal_stress > 0.0, "Preparation/normal stress must be positive");
  require(!cfg_.diameters.empty(), "Particles/diameters is empty");
  // The box must hold several of the largest grains across (ASTM D3080 asks for 10 d_max in
  // the lab; 5 d_max is the smallest box accepted here, see docs/user_guide.md).
  const double d_largest = *std::max_element(cfg_.diameters.begin(), cfg_.diameters.end());
  require(!cfg_.specimen_data.empty() || cfg_.diameter >= kMinBoxOverGrain * d_largest,
          "Box/diameter = " + num(cfg_.diameter * 1e3) + " mm is below " + num(kMinBoxOverGrain) +
              " x the largest of Particles/diameters (" + num(d_largest * 1e3) + " mm); allowed: >= " +
              num(kMinBoxOverGrain * d_largest * 1e3) + " mm");
  // Random close packing of spheres has a solid fraction of about 0.64 (e = 0.5625); a
  // specimen prepared by pouring cannot be denser.
  require(cfg_.target_void_ratio == 0.0 || cfg_.target_void_ratio >= kRandomCloseVoidRatio,
          "Preparation/target void ratio = " + std::to_string(cfg_.target_void_ratio) +
              " is below the random close packing of spheres (e = 0.5625); allowed: 0 (none) or >= 0.5625");
  require(cfg_.ring_lateral_stiffness >= 0.0,
          "Box/ring lateral stiffness = " + num(cfg_.ring_lateral_stiffness) +
              " N/m is not allowed: it must be >= 0 (0: the upper box is held rigidly)");
  require(cfg_.upper_box_mass > 0.0, "Box/upper box mass = " + num(cfg_.upper_box_mass) + " kg is not allowed: it must be > 0");
  require(cfg_.specimen_max_overlap >= 0.0 && cfg_.specimen_max_overlap <= 1.0,
          "Specimen/max overlap fraction = " + num(cfg_.specimen_max_overlap) + " is not allowed: it must be in [0, 1]");
  require(cfg_.frame_stiffness >= 0.0, "Cap/frame stiffness = " + num(cfg_.frame_stiffness) +
                                           " N/m is not allowed: it must be >= 0 (0: the servo moves the cap directly)");
  build_box();
  for (const auto& [type, which] : {std::pair{cfg_.bottom_plate, "bottom"}, std::pair{cfg_.top_plate, "top"}}) {
    PlateSpec p = cfg_.plate_defaults;
    p.type = type;
    p.d_max = d_max_;
    check_projection_fits(p, cfg_.height, which);
  }
  check_frame();
  if (cfg_.ring_lateral_stiffness > 0.0) sim_->add_step_hook([this](Simulation& s) { step_upper_box(s); });
  parameter_hash_ = compute_parameter_hash();
  n_setup_particles_ = sim_->particles().size();
}

void DirectShear::check_frame() const {
  // The frame springs are integrated implicitly, which is stable for any stiffness; a time step
  // above the explicit limit dt < 2 / omega, omega = sqrt(k / m), would still not resolve
  // the frame's oscillation (the implicit step damps it away), so such input is refused: a
  // frame that stiff is rigid for the specimen (use 0).
  const double dt = sim_->dt();
  auto check = [&](double k, double m, const std::string& what, const std::string& mass_name) {
    if (!(k > 0.0)) return;
    const double omega = std::sqrt(k / m);  // natural frequency of the spring-mass (rad/s)
    require(dt * omega < 2.0, what + " = " + num(k) + " N/m with a moving mass of " + num(m) + " kg (" + mass_name +
                                  ") gives omega = sqrt(k/m) = " + num(omega) + " rad/s: the time step " + num(dt) +
                                  " s must be below 2/omega = " + num(2.0 / omega) +
                                  " s (lower the stiffness, raise the mass, or set 0 for a rigid frame)");
  };
  check(cfg_.ring_lateral_stiffness, cfg_.upper_box_mass + cfg_.cap_mass, "Box/ring lateral stiffness",
        "Box/upper box mass + Cap/mass");
  check(cfg_.frame_stiffness, cfg_.cap_mass, "Cap/frame stiffness", "Cap/mass");
}

void DirectShear::build_box() {
  const double r_box = 0.5 * cfg_.diameter;
  const bool from_file = !cfg_.specimen_data.empty();
  ParticleData p;
  std::vector<double> sorted = cfg_.diameters;
  if (from_file) {
    // The sizes come from the file's spheres: d_max sets the rib spacing and the cap's
    // clearances, d50 the inertial number.
    p = read_specimen();
    sorted.clear();
    for (std::size_t i = 0; i < p.n_owned(); ++i) sorted.push_back(2.0 * p.radius[i]);
  }
  std::sort(sorted.begin(), sorted.end());
  d_max_ = sorted.back();
  d50_ = sorted[sorted.size() / 2];
  require(!from_file || cfg_.diameter >= kMinBoxOverGrain * d_max_,
          "Box/diameter = " + num(cfg_.diameter * 1e3) + " mm is below " + num(kMinBoxOverGrain) +
              " x the largest sphere of Specimen/data file = '" + cfg_.specimen_data + "' (" + num(d_max_ * 1e3) +
              " mm); allowed: >= " + num(kMinBoxOverGrain * d_max_ * 1e3) + " mm");
  area_ = inscribed_polygon_area(r_box, cfg_.plate_defaults.segments);

  // Plates: bottom facing up with its base at z = 0; cap facing down, parked above the cloud.
  PlateSpec bs = cfg_.plate_defaults, ts = cfg_.plate_defaults;
  bs.type = cfg_.bottom_plate;
  ts.type = cfg_.top_plate;
  bs.diameter = cfg_.diameter;
  ts.diameter = cfg_.diameter - 2.0 * cfg_.cap_clearance;
  bs.d_max = ts.d_max = d_max_;
  try {
    bottom_ = make_plate(bs);
    top_ = make_plate(ts);
    if (cfg_.bottom_surface.n_triangles() > 0) bottom_.mesh = cfg_.bottom_surface;
    if (cfg_.top_surface.n_triangles() > 0) top_.mesh = cfg_.top_surface;
  } catch (const InputError& e) {
    throw InputError(std::string("Plates: ") + e.what());
  }
  place_plate(bottom_, 0.0, false);
  const double proj_bottom = projection_height(bs);
  const double split = 0.5 * cfg_.height;
  const double ring_top = 1.5 * cfg_.height;
  const double cloud_bottom = proj_bottom + 0.5 * d_max_;
  double cloud_top = cloud_bottom + cfg_.cloud_height_factor * cfg_.diameter;
  if (from_file) {
    // The cap is parked above the file's spheres and the rings.
    cloud_top = ring_top;
    for (std::size_t i = 0; i < p.n_owned(); ++i) cloud_top = std::max(cloud_top, p.z[i] + p.radius[i]);
  }
  const double cap_park = cloud_top + 2.0 * d_max_ + projection_height(ts);
  place_plate(top_, cap_park, true);
  projection_volume_ = projection_volume(bottom_) + projection_volume(top_);

  // Cloud of equal numbers of each size in the tall cylinder above the box.
  CloudSpec cloud;
  for (double d : cfg_.diameters) cloud.radii.push_back(0.5 * d);
  cloud.count = cfg_.n_particles;
  cloud.density = cfg_.particle.density;
  cloud.cylinder_radius = r_box;
  cloud.z_min = cloud_bottom;
  cloud.z_max = cloud_top;
  cloud.gap = 0.05 * 0.5 * sorted.front();
  cloud.seed = cfg_.seed;
  try {
    if (!from_file) p = random_cloud_in_cylinder(cloud);
  } catch (const InputError& e) {
    throw InputError(std::string("Particles/number = ") + std::to_string(cfg_.n_particles) +
                     " does not fit the cloud cylinder (Specimen/cloud height factor = " +
                     std::to_string(cfg_.cloud_height_factor) + "): " + e.what());
  }
  n_mobile_ = p.n_owned();
  MaterialTable mt;
  m_particle_ = mt.add(cfg_.particle);
  m_box_ = mt.add(cfg_.box);
  m_plate_ = mt.add(cfg_.plate);
  // Boundary friction is an interface property: Table 4.2 gives the particle-box and
  // particle-plate coefficients themselves (0.0 and 10.0 for the plates), and LIGGGHTS, which
  // ran the shearing, takes friction per type pair. So these two pairs take the box's and the
  // plate's friction as given instead of the harmonic mean with the particles' friction.
  auto interface = [](const Material& grain, const Material& wall) {
    auto mix = [](double a, double b) { return a + b > 0.0 ? 2.0 * a * b / (a + b) : 0.0; };
    PairProperties pp;
    pp.restitution = mix(grain.restitution, wall.restitution);
    pp.friction = wall.friction;
    pp.rolling_friction = mix(grain.rolling_friction, wall.rolling_friction);
    return pp;
  };
  mt.set_pair(m_particle_, m_box_, interface(cfg_.particle, cfg_.box));
  mt.set_pair(m_particle_, m_plate_, interface(cfg_.particle, cfg_.plate));
  // Glued balls of F plates: fixed particles carried by the plate's body.
  std::int64_t next_id = static_cast<std::int64_t>(cfg_.n_particles);
  if (from_file) {
    next_id = 0;
    for (std::size_t i = 0; i < p.n_owned(); ++i) {
      p.material[i] = m_particle_;
      next_id = std::max(next_id, p.id[i] + 1);
    }
  }
  for (const Vec3& c : bottom_.ball_centres) {
    const std::size_t i = p.add(next_id++, c, bottom_.ball_radius, cfg_.plate.density > 0 ? cfg_.plate.density : 7780, m_plate_);
    p.fixed[i] = kLowerTag;
  }
  for (const Vec3& c : top_.ball_centres) {
    const std::size_t i = p.add(next_id++, c, top_.ball_radius, cfg_.plate.density > 0 ? cfg_.plate.density : 7780, m_plate_);
    p.fixed[i] = kCapTag;
  }

  SimulationSettings s;
  const double dt_r = rayleigh_time_step(p, mt);
  s.dt = choose_time_step(cfg_.time_step, cfg_.safety_factor, dt_r, "Time/time step");
  s.contact.rolling = cfg_.rolling;
  s.gravity = cfg_.gravity;
  s.skin = cfg_.skin;
  s.sort_interval = cfg_.sort_interval;
  sim_ = std::make_unique<Simulation>(std::move(p), std::move(mt), s);

  const double r_out = r_box + cfg_.ring_wall;
  w_bottom_ = sim_->add_wall(std::make_unique<MeshWall>("bottom_plate", m_plate_, bottom_.mesh));
  w_lower_ = sim_->add_wall(std::make_unique<MeshWall>(
      "lower_ring", m_box_, make_ring(r_box, r_out, -0.2 * cfg_.height, split - 0.5 * cfg_.ring_gap,
                                      cfg_.plate_defaults.segments)));
  w_upper_ = sim_->add_wall(std::make_unique<MeshWall>(
      "upper_ring", m_box_, make_ring(r_box, r_out, split + 0.5 * cfg_.ring_gap, ring_top,
                                      cfg_.plate_defaults.segments)));
  w_column_ = sim_->add_wall(std::make_unique<CylinderWall>("pour_column", m_box_, 0.0, 0.0, r_box,
                                                             ring_top, 1e300));
  w_cap_ = sim_->add_wall(std::make_unique<MeshWall>("cap_plate", m_plate_, top_.mesh));

  auto lower = std::make_unique<RigidBody>("lower_box", Vec3{0, 0, 0}, 0.0, Vec3{});
  lower->attach_wall(*sim_, w_bottom_);
  lower->attach_wall(*sim_, w_lower_);
  lower->attach_particles(kLowerTag);
  require(cfg_.cap_tilt == "fixed" || cfg_.cap_tilt == "free" || cfg_.cap_tilt == "spring",
          "Cap/tilt = '" + cfg_.cap_tilt + "' is not one of fixed, free, spring");
  require(cfg_.cap_mass > 0.0, "Cap/mass must be positive");
  require(cfg_.cap_tilt_stiffness >= 0.0 && cfg_.cap_tilt_damping >= 0.0,
          "Cap/tilt stiffness and tilt damping must be >= 0");
  require(cfg_.cap_tilt != "spring" || cfg_.cap_tilt_stiffness > 0.0,
          "Cap/tilt stiffness must be positive with Cap/tilt = spring");
  const double rc = 0.5 * ts.diameter;
  const double i_tilt = cfg_.cap_mass * (0.25 * rc * rc + cfg_.cap_thickness * cfg_.cap_thickness / 12.0);
  auto cap = std::make_unique<RigidBody>("cap", Vec3{0, 0, cap_park}, cfg_.cap_mass,
                                         Vec3{i_tilt, i_tilt, 0.5 * cfg_.cap_mass * rc * rc});
  cap->attach_wall(*sim_, w_cap_);
  cap->attach_particles(kCapTag);
  b_lower_ = sim_->add_body(std::move(lower));
  b_cap_ = sim_->add_body(std::move(cap));
  // Upper box: the upper ring (and, through the cap, the cap's lateral load), on the load
  // cell's spring along x while shearing with Box/ring lateral stiffness > 0. It moves as a
  // whole with the cap, whose mass it includes.
  upper_ = std::make_unique<RigidBody>("upper_box", Vec3{0, 0, 0}, cfg_.upper_box_mass + cfg_.cap_mass, Vec3{});
  upper_->attach_wall(*sim_, w_upper_);
  z_bottom_face_ = 0.0;
  if (from_file) check_specimen_in_box();
}

ParticleData DirectShear::read_specimen() const {
  const std::string& path = cfg_.specimen_data;
  DataFileContents d;
  try {
    d = read_lammps_data(path, 0, cfg_.specimen_max_overlap);
  } catch (const InputError& e) {
    throw InputError(std::string("Specimen/data file: ") + e.what());
  }
  ParticleData& p = d.particles;
  require(p.n_owned() > 0, "Specimen/data file: " + path + ": the file holds no atoms");
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    // Atom type t was given material t - 1: every sphere takes Materials/particle.
    require(p.material[i] == 0, "Specimen/data file: " + path + ": atom " + std::to_string(p.id[i]) +
                                    " has atom type " + std::to_string(p.material[i] + 1) +
                                    "; every sphere takes the properties of Materials/particle: allowed: atom type 1");
    p.set_position(i, p.position(i) + cfg_.specimen_offset);
  }
  return std::move(p);
}

void DirectShear::check_specimen_in_box() const {
  // Overlap delta = r - (distance from the centre to the wall surface), refused above
  // Specimen/max overlap fraction of the radius (over 100 %: the centre lies beyond the wall).
  const ParticleData& p = sim_->particles();
  const double frac = cfg_.specimen_max_overlap;
  const int n = cfg_.plate_defaults.segments;
  const double r_box = 0.5 * cfg_.diameter, apothem = r_box * std::cos(kPi / n);
  const double split = 0.5 * cfg_.height, ring_top = 1.5 * cfg_.height;
  const TriangleMesh& plate = dynamic_cast<const MeshWall&>(sim_->wall(w_bottom_)).mesh();
  double plate_top = z_bottom_face_;
  for (const Vec3& v : plate.vertices) plate_top = std::max(plate_top, v.z);
  std::vector<std::size_t> balls;
  for (std::size_t j = 0; j < p.n_owned(); ++j)
    if (p.fixed[j] == kLowerTag) {
      balls.push_back(j);
      plate_top = std::max(plate_top, p.z[j] + p.radius[j]);
    }
  const std::string plate_name = "bottom plate (Plates/bottom = " + cfg_.bottom_plate + ")";
  auto check = [&](std::size_t i, double overlap, double r_ref, const std::string& wall) {
    if (overlap <= frac * r_ref) return;
    throw InputError("Specimen/data file: " + cfg_.specimen_data + ": atom " + std::to_string(p.id[i]) + " overlaps the " +
                     wall + " by " + num(overlap * 1e3) + " mm = " + num(100.0 * overlap / r_ref) + " % of its radius" +
                     (overlap > r_ref ? " (its centre lies beyond the wall)" : "") + "; allowed: up to " +
                     num(100.0 * frac) + " % (Specimen/max overlap fraction; positions moved by Specimen/offset = " +
                     num(cfg_.specimen_offset.x) + ", " + num(cfg_.specimen_offset.y) + ", " + num(cfg_.specimen_offset.z) +
                     " m)");
  };
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    if (p.fixed[i]) continue;
    const double r = p.radius[i];
    const Vec3 x = p.position(i);
    // Rings: the inner face of the polygon sector holding the centre (vertices on the circle,
    // the first on +x), whose plane lies at the apothem R cos(pi / n).
    if (x.z - r < ring_top) {
      const double sector = 2.0 * kPi / n;
      double angle = std::atan2(x.y, x.x);
      if (angle < 0.0) angle += 2.0 * kPi;
      const double mid = (std::floor(angle / sector) + 0.5) * sector;
      const double dist = apothem - (x.x * std::cos(mid) + x.y * std::sin(mid));
      check(i, r - dist, r, x.z < split ? "wall lower_ring" : "wall upper_ring");
    }
    if (x.z + r > ring_top) check(i, r - (r_box - std::hypot(x.x, x.y)), r, "wall pour_column");
    if (x.z - r >= plate_top) continue;
    // Bottom plate: the nearest point of its surface; the centre lies inside the plate when it
    // is below the surface at its (x, y) (the surface is a height field facing up).
    double d_min = std::numeric_limits<double>::infinity(), surface = -std::numeric_limits<double>::infinity();
    for (std::size_t t = 0; t < plate.n_triangles(); ++t) {
      const Vec3 a = plate.vertex(t, 0), b = plate.vertex(t, 1), c = plate.vertex(t, 2);
      int region = 0;
      Vec3 bary;
      d_min = std::min(d_min, norm(x - closest_point_on_triangle(x, a, b, c, region, bary)));
      const double area2 = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);  // 2 x projected area
      if (!(area2 > 0.0)) continue;  // faces not facing up
      const double wb = ((x.x - a.x) * (c.y - a.y) - (c.x - a.x) * (x.y - a.y)) / area2;
      const double wc = ((b.x - a.x) * (x.y - a.y) - (x.x - a.x) * (b.y - a.y)) / area2;
      if (wb >= 0.0 && wc >= 0.0 && wb + wc <= 1.0) surface = std::max(surface, a.z + wb * (b.z - a.z) + wc * (c.z - a.z));
    }
    check(i, x.z < surface ? r + d_min : r - d_min, r, plate_name);
    for (const std::size_t j : balls) {
      const double overlap = r + p.radius[j] - norm(x - p.position(j));  // delta = r_i + r_j - |x_i - x_j|
      check(i, overlap, std::min(r, p.radius[j]), "glued balls of the " + plate_name);
    }
  }
}

void DirectShear::write_specimen_data(const std::string& path) const {
  const double r_box = 0.5 * cfg_.diameter;
  const double shift = sim_->body(b_lower_).position().x;
  std::ostringstream title;
  title << std::setprecision(9) << "direct_shear specimen at t = " << sim_->time() << " s (step " << sim_->step_count()
        << "), atom_style sphere, SI units; box frame: axis at x = y = 0, bottom plate base at z = 0";
  write_lammps_data(path, sim_->particles(), {-r_box + std::min(0.0, shift), -r_box, z_bottom_face_},
                    {r_box + std::max(0.0, shift), r_box, cap_height()}, title.str(), m_particle_);
}

TriangleMesh DirectShear::preview_geometry() const {
  std::vector<std::array<Vec3, 3>> soup;
  for (std::size_t w : {w_bottom_, w_lower_, w_upper_, w_cap_}) {
    const auto& m = dynamic_cast<const MeshWall&>(sim_->wall(w)).mesh();
    for (std::size_t t = 0; t < m.n_triangles(); ++t) soup.push_back({m.vertex(t, 0), m.vertex(t, 1), m.vertex(t, 2)});
  }
  return TriangleMesh::from_soup(soup, 0.0);
}

double DirectShear::cap_height() const { return sim_->body(b_cap_).position().z; }

double DirectShear::void_ratio() const {
  const ParticleData& p = sim_->particles();
  double vs = 0.0;
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    if (!p.fixed[i]) vs += 4.0 / 3.0 * kPi * std::pow(p.radius[i], 3);
  const double v = area_ * (cap_height() - z_bottom_face_) - projection_volume_;
  return v / vs - 1.0;  // e = V_voids / V_solids
}

double DirectShear::shear_displacement() const {
  return state_.phase >= kPhaseShear ? sim_->body(b_lower_).position().x - state_.shear_start_x : 0.0;
}

double DirectShear::normal_stress() const { return sim_->body(b_cap_).force().z / area_; }

double DirectShear::shear_force() const {
  // The load cell holds the upper ring and the cap: the particles push them along +x.
  return sim_->wall(w_upper_).force().x + sim_->body(b_cap_).force().x;
}

double DirectShear::upper_box_displacement() const { return upper_->displacement().x; }

double DirectShear::frame_compression() const {
  const RigidBody& cap = sim_->body(b_cap_);
  return cap.servo_frame_stiffness(2) > 0.0 ? cap.position().z - cap.actuator(2) : 0.0;
}

double DirectShear::corrected_area() const {
  return overlap_area(cfg_.diameter, shear_displacement()) * area_ / (0.25 * kPi * cfg_.diameter * cfg_.diameter);
}

double DirectShear::inertial_number() const {
  // I = gamma_dot d50 sqrt(rho / sigma_n), gamma_dot = v / (10 d50): the shear band taken as
  // ten median diameters thick (documented assumption).
  const double gamma_dot = cfg_.shear_velocity / (10.0 * d50_);
  return gamma_dot * d50_ * std::sqrt(cfg_.particle.density / cfg_.normal_stress);
}

void DirectShear::check_containment() const {
  const ParticleData& p = sim_->particles();
  const Vec3 lower = sim_->body(b_lower_).position();
  const double upper = upper_->position().x;
  const double r_box = 0.5 * cfg_.diameter, tol = d_max_;
  const bool capped = state_.phase >= kPhaseConsolidate;
  std::size_t out = 0;
  std::int64_t first = -1;
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    if (p.fixed[i]) continue;
    const Vec3 x = p.position(i);
    const double split = 0.5 * cfg_.height;
    // Below the split plane particles belong to the lower ring, above it to the upper one.
    const double cx = x.z < split ? lower.x : upper, cy = x.z < split ? lower.y : 0.0;
    bool outside = std::hypot(x.x - cx, x.y - cy) > r_box + tol && std::hypot(x.x - lower.x, x.y - lower.y) > r_box + tol;
    outside = outside || x.z < z_bottom_face_ - tol || (capped && x.z > cap_height() + tol);
    if (outside) {
      if (first < 0) first = p.id[i];
      ++out;
    }
  }
  if (out > 0)
    throw SimulationError(std::to_string(out) + " particle(s) left the box (first id " +
                          std::to_string(first) + ") at t = " + std::to_string(sim_->time()) + " s");
}

bool DirectShear::top_particle_rests() const {
  const ParticleData& p = sim_->particles();
  std::size_t top = p.n_owned();
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    if (!p.fixed[i] && (top == p.n_owned() || p.z[i] + p.radius[i] > p.z[top] + p.radius[top])) top = i;
  if (top == p.n_owned()) return true;
  const double tol = 0.02 * p.radius[top];
  if (p.z[top] - p.radius[top] < z_bottom_face_ + tol) return true;
  const Vec3 xt = p.position(top);
  for (std::size_t j = 0; j < p.size(); ++j) {
    if (j == top) continue;
    const double reach = p.radius[top] + p.radius[j] + tol;
    const Vec3 d = p.position(j) - xt;
    if (d.x * d.x + d.y * d.y + d.z * d.z < reach * reach) return true;
  }
  return false;
}

std::vector<double> DirectShear::csv_row() const {
  const double a0 = area_, ac = corrected_area();
  const double f = shear_force();
  return {static_cast<double>(sim_->step_count()), sim_->time(), shear_displacement() * 1e3,
          f / a0 * 1e-3, f / ac * 1e-3, normal_stress() * 1e-3,
          (cap_height() - state_.cap_start_z) * 1e3, void_ratio(), sim_->coordination_number(),
          sim_->particles().kinetic_energy(), inertial_number(),
          sim_->body(b_cap_).angles().x, sim_->body(b_cap_).angles().y};
}

void DirectShear::start_consolidation(std::ostream& log) {
  Simulation& sim = *sim_;
  const ParticleData& p = sim.particles();
  if (cfg_.preparation_friction >= 0.0)
    sim.set_pair_friction(m_particle_, m_particle_, cfg_.particle.friction);
  double top = 0.0;
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    if (!p.fixed[i]) top = std::max(top, p.z[i] + p.radius[i]);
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
  if (kl > 0.0) {
    upper_->set_spring(0, kl, 2.0 * std::sqrt(kl * (cfg_.upper_box_mass + cfg_.cap_mass)));
    upper_->restore_motion({state_.upper_box_x, 0, 0}, {state_.upper_box_v, 0, 0});
  }
  if (kv > 0.0) {
    RigidBody& cap = sim_->body(b_cap_);
    cap.set_servo_frame(2, kv, 2.0 * std::sqrt(kv * cfg_.cap_mass));
    cap.set_actuator(2, state_.actuator_z);
  }
}

void DirectShear::step_upper_box(Simulation& sim) {
  if (state_.phase < kPhaseShear) return;
  // The cap sits in the upper ring: its lateral load goes to the upper box, whose x motion it
  // follows.
  RigidBody& cap = sim.body(b_cap_);
  upper_->set_applied(0, cap.force().x);
  upper_->update(sim, true);
  cap.drive(sim, 0, upper_->velocity().x);
}

std::uint64_t DirectShear::compute_parameter_hash() const {
  // Everything that shapes the trajectory: the configuration's numbers, the materials, the
  // generated plate surfaces (type, sizes, STL content) and the time step.
  std::string b;
  auto put = [&](const auto& v) { b.append(reinterpret_cast<const char*>(&v), sizeof v); };
  auto put_string = [&](const std::string& t) {
    put(t.size());
    b += t;
  };
  auto put_mesh = [&](const TriangleMesh& m) {
    put(m.vertices.size());
    for (const Vec3& v : m.vertices) put(v);
    put(m.triangles.size());
    for (const auto& t : m.triangles) put(t);
  };
  auto put_material = [&](const Material& m) {
    put_string(m.name);
    for (double v : {m.youngs_modulus, m.poisson_ratio, m.density, m.restitution, m.friction, m.rolling_friction}) put(v);
  };
  const DirectShearConfig& c = cfg_;
  for (double v : {c.diameter, c.height, c.ring_gap, c.ring_wall, c.cap_clearance, c.ring_lateral_stiffness,
                   c.upper_box_mass, c.frame_stiffness, c.cloud_height_factor, c.time_step, c.safety_factor,
                   c.preparation_friction, c.settle_time_max, c.settle_kinetic_energy, c.normal_stress,
                   c.consolidation_time, c.target_void_ratio, c.spin_time, c.spin_rate, c.servo_gain,
                   c.servo_max_speed, c.cap_tilt_stiffness, c.cap_tilt_damping, c.cap_mass, c.cap_thickness,
                   c.shear_velocity, c.shear_displacement, c.record_interval, c.frame_interval,
                   c.measurement_radius, sim_->dt()})
    put(v);
  put(c.n_particles);
  put(c.seed);
  put(static_cast<int>(c.rolling));
  // Gravity, skin and sort interval only when changed: the hash of a run at the defaults is
  // that of the versions before they were read.
  const DirectShearConfig defaults;
  if (norm(c.gravity - defaults.gravity) != 0.0 || c.skin != defaults.skin ||
      c.sort_interval != defaults.sort_interval) {
    put(c.gravity);
    put(c.skin);
    put(c.sort_interval);
  }
  put_string(c.top_plate);
  put_string(c.bottom_plate);
  put_string(c.cap_tilt);
  put(c.diameters.size());
  for (double d : c.diameters) put(d);
  put(c.profile_at.size());
  for (double d : c.profile_at) put(d);
  put_material(c.particle);
  put_material(c.box);
  put_material(c.plate);
  for (const PlateGeometry* g : {&top_, &bottom_}) {
    put_mesh(g->mesh);
    put(g->ball_centres.size());
    for (const Vec3& v : g->ball_centres) put(v);
    put(g->ball_radius);
  }
  // The add-on's entries (the compliant boundary's) only with an add-on: a rigid-boundary run
  // keeps the hash of the versions before they were hashed.
  if (add_on_)
    for (const auto& [entry, value] : add_on_->parameters()) {
      put_string(entry);
      put_string(value);
    }
  if (!c.specimen_data.empty()) {
    // A specimen from a data file: its spheres as placed (and how the run starts), so that a
    // checkpoint of another file's specimen is refused.
    put_string(c.specimen_data);
    put(c.specimen_settle);
    const ParticleData& p = sim_->particles();
    for (std::size_t i = 0; i < p.n_owned(); ++i)
      for (double v : {p.x[i], p.y[i], p.z[i], p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i], p.wz[i], p.radius[i], p.mass[i]})
        put(v);
  }
  return fnv1a64(b);
}

void DirectShear::set_add_on(std::shared_ptr<DirectShearAddOn> a) {
  add_on_ = std::move(a);
  parameter_hash_ = compute_parameter_hash();
}

namespace {
// The add-on's entries in a checkpoint: a text block behind its state, found again by its
// first line when the parameter hash differs (the rest of the payload is then not read).
constexpr char kEntriesBegin[] = "add-on entries of the run\n";
constexpr char kEntriesEnd[] = "end of add-on entries\n";

std::string entries_text(const std::vector<std::pair<std::string, std::string>>& entries) {
  std::string t = kEntriesBegin;
  for (const auto& [entry, value] : entries) t += entry + " = " + value + "\n";
  return t + kEntriesEnd;
}

// The entries of the last block in payload; false when it holds none.
bool find_entries(const std::string& payload, std::vector<std::pair<std::string, std::string>>& entries) {
  const std::size_t begin = payload.rfind(kEntriesBegin);
  if (begin == std::string::npos) return false;
  const std::size_t end = payload.find(kEntriesEnd, begin);
  if (end == std::string::npos) return false;
  std::istringstream in(payload.substr(begin + sizeof kEntriesBegin - 1, end - begin - (sizeof kEntriesBegin - 1)));
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t eq = line.find(" = ");
    if (eq == std::string::npos) return false;
    entries.emplace_back(line.substr(0, eq), line.substr(eq + 3));
  }
  return true;
}

// "E = a here, b in the checkpoint" for each entry whose values differ, joined by "; ".
std::string entry_differences(const std::vector<std::pair<std::string, std::string>>& here,
                              const std::vector<std::pair<std::string, std::string>>& there) {
  std::string out;
  auto add = [&](const std::string& entry, const std::string& a, const std::string& b) {
    out += (out.empty() ? "" : "; ") + entry + " = " + a + " here, " + b + " in the checkpoint";
  };
  auto value = [](const auto& list, const std::string& entry) -> const std::string* {
    for (const auto& [e, v] : list)
      if (e == entry) return &v;
    return nullptr;
  };
  for (const auto& [entry, v] : here) {
    const std::string* w = value(there, entry);
    if (!w) add(entry, v, "not recorded");
    else if (*w != v) add(entry, v, *w);
  }
  for (const auto& [entry, w] : there)
    if (!value(here, entry)) add(entry, "not set", w);
  return out;
}
}  // namespace

std::string DirectShear::add_on_differences(const std::string& path) const {
  std::string payload;
  try {
    payload = read_checkpoint(path, identity(), false);
  } catch (const InputError&) {
    return {};  // not a hash mismatch: the first message stands alone
  }
  std::vector<std::pair<std::string, std::string>> there;
  const std::vector<std::pair<std::string, std::string>> here =
      add_on_ ? add_on_->parameters() : std::vector<std::pair<std::string, std::string>>{};
  const bool recorded = find_entries(payload, there);
  if (!recorded && here.empty()) return {};
  // The first entry names the add-on (Boundary/model = compliant).
  if (!recorded)
    return "it records no " + here.front().first + " (written with the rigid boundary or by an earlier version), this run has " +
           here.front().first + " = " + here.front().second;
  if (here.empty())
    return "it was written with " + there.front().first + " = " + there.front().second +
           ", this run has none (the rigid boundary)";
  return entry_differences(here, there);
}

CheckpointIdentity DirectShear::identity() const { return {parameter_hash_, n_setup_particles_}; }

void DirectShear::save_checkpoint(const std::string& path, const DemOutputState* output) const {
  DirectShearState st = state_;
  st.has_upper_box = st.phase >= kPhaseShear && cfg_.ring_lateral_stiffness > 0.0;
  st.upper_box_x = upper_->position().x;
  st.upper_box_v = upper_->velocity().x;
  st.has_actuator = st.phase >= kPhaseShear && cfg_.frame_stiffness > 0.0;
  st.actuator_z = sim_->body(b_cap_).actuator(2);
  // Payload: the engine's state, then the procedure's: phase state, the upper box (a body
  // outside the simulation), the displacement profile's reference positions, the output
  // counters (frames, next frame and row times) and the add-on's state.
  std::ostringstream o(std::ios::binary);
  sim_->save_state(o);
  bin::put_string(o, st.serialise());
  upper_->save(o);
  bin::put_array(o, profile_reference_);
  const std::uint8_t has_output = output != nullptr;
  bin::put(o, has_output);
  bin::put(o, output ? *output : DemOutputState{});
  const std::uint8_t has_add_on = add_on_ != nullptr;
  bin::put(o, has_add_on);
  bin::put_string(o, add_on_ ? add_on_->save_state() : std::string());
  if (add_on_) bin::put_string(o, entries_text(add_on_->parameters()));
  write_checkpoint(path, identity(), o.str());
}

void DirectShear::load_checkpoint(const std::string& path) {
  std::string payload;
  try {
    payload = read_checkpoint(path, identity());
  } catch (const InputError& e) {
    const std::string differs = add_on_differences(path);
    if (differs.empty()) throw;
    throw InputError(std::string(e.what()) + ": " + differs);
  }
  std::istringstream in(payload, std::ios::binary);
  try {
    sim_->load_state(in);
    std::string text;
    bin::get_string(in, text);
    state_ = DirectShearState::parse(text);
    upper_->load(in);
    bin::get_array(in, profile_reference_);
    std::uint8_t has_output = 0, has_add_on = 0;
    bin::get(in, has_output);
    bin::get(in, output_state_);
    has_output_state_ = has_output != 0;
    bin::get(in, has_add_on);
    std::string add_on;
    bin::get_string(in, add_on);
    if (add_on_ && !has_add_on) throw InputError("it was written without the compliant boundary this run uses");
    if (!add_on_ && has_add_on) throw InputError("it was written with a compliant boundary this run does not use");
    if (add_on_) {
      add_on_->load_state(add_on);
      std::string entries;
      bin::get_string(in, entries);
      std::vector<std::pair<std::string, std::string>> there;
      if (!find_entries(entries, there)) throw InputError("its add-on entries are missing");
      const std::string differs = entry_differences(add_on_->parameters(), there);
      if (!differs.empty()) throw InputError("written with other entries: " + differs);
    }
    if (in.peek() != std::char_traits<char>::eof()) throw InputError("unexpected data after the state");
    restore_frame();
  } catch (const InputError& e) {
    std::string what = e.what();
    if (what.rfind("checkpoint: ", 0) == 0) what = what.substr(12);
    throw InputError("checkpoint '" + path + "': " + what);
  }
}

void DirectShear::set_cap_tilt() {
  RigidBody& cap = sim_->body(b_cap_);
  for (int k : {3, 4}) {
    if (cfg_.cap_tilt == "free") cap.set_free(k, 0.0);
    else if (cfg_.cap_tilt == "spring") cap.set_spring(k, cfg_.cap_tilt_stiffness, cfg_.cap_tilt_damping);
    else cap.set_prescribed(k, 0.0);
  }
}

void DirectShear::load_specimen(const std::string& path) {
  // The checkpoint restores the friction table of the run that prepared the specimen; the
  // coefficients of this configuration were set when the materials were built.
  Simulation& sim = *sim_;
  const int n = sim.materials().size();
  std::vector<double> mu(static_cast<std::size_t>(n * n));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) mu[i * n + j] = sim.materials().pair(i, j).friction;
  // A specimen may be sheared with other frictions or stresses than it was prepared with:
  // its parameter hash is not compared, the set-up (particles, walls, bodies) is.
  std::istringstream in(read_checkpoint(path, identity(), false), std::ios::binary);
  try {
    sim.load_state(in);
    std::string text;
    bin::get_string(in, text);
    state_ = DirectShearState::parse(text);  // a specimen is taken without add-on state
  } catch (const InputError& e) {
    throw InputError("Checkpoint/specimen = '" + path + "': " + e.what());
  }
  // The frame springs start with the shear (start_shear); a specimen that is already being
  // sheared would carry the motion of the frame it was sheared with.
  const bool frame = cfg_.ring_lateral_stiffness > 0.0 || cfg_.frame_stiffness > 0.0;
  require(state_.phase < kPhaseShear || (!frame && !state_.has_upper_box && !state_.has_actuator),
          "Checkpoint/specimen = '" + path + "' was written while shearing; with a compliant loading frame " +
              "(Box/ring lateral stiffness, Cap/frame stiffness) take the specimen.ckpt written before shearing");
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) sim.set_pair_friction(i, j, mu[i * n + j]);
  set_normal_stress(cfg_.normal_stress);
  if (state_.phase >= kPhaseConsolidate) set_cap_tilt();
}

void DirectShear::set_normal_stress(double sigma) {
  require(sigma > 0.0, "normal stress must be positive");
  cfg_.normal_stress = sigma;
  RigidBody& cap = sim_->body(b_cap_);
  if (cap.mode(2) == DofMode::servo) cap.servo(2).target_force = sigma * area_;
}

void DirectShear::write_profile(const std::string& folder, std::size_t k) const {
  const auto now = positions_by_id(sim_->particles());
  const auto prof = displacement_profile(profile_reference_, now, z_bottom_face_, cap_height(), 20);
  char name[64];
  std::snprintf(name, sizeof name, "/displacement_profile_%02zu.csv", k);
  CsvWriter w(folder + name, {"z_low_mm", "z_high_mm", "count", "dx_mm", "dy_mm", "dz_mm"});
  for (const auto& b : prof)
    w.row({b.z_low * 1e3, b.z_high * 1e3, static_cast<double>(b.count), b.mean_displacement.x * 1e3,
           b.mean_displacement.y * 1e3, b.mean_displacement.z * 1e3});
}

bool DirectShear::run(const std::string& folder, const OutputParameters& out, double checkpoint_minutes,
                      const std::function<bool()>& stop, std::ostream& log, bool restarted) {
  Simulation& sim = *sim_;
  const std::string ckpt = folder + "/checkpoint.ckpt";
  // A restarted run continues the series and tables of the run it continues: they are cut
  // back to the checkpoint's step first, so that no row or frame appears twice.
  DemOutput vtk(folder, out);
  std::vector<std::string> cols = csv_columns();
  const auto spheres = cfg_.measurement_radius > 0.0
                           ? default_measurement_spheres(cfg_.diameter, cfg_.height, 0.5 * cfg_.height, cfg_.measurement_radius)
                           : std::vector<MeasurementSphere>{};
  for (std::size_t k = 0; k < spheres.size(); ++k)
    for (const char* q : {"void_ratio", "sxx_kPa", "syy_kPa", "szz_kPa", "sxz_kPa"})
      cols.push_back("ms" + std::to_string(k + 1) + "_" + q);
  if (add_on_)
    for (const std::string& c : add_on_->csv_columns()) cols.push_back(c);
  // Loading-frame compliance: columns at the end, only where used.
  const bool lateral = cfg_.ring_lateral_stiffness > 0.0, vertical = cfg_.frame_stiffness > 0.0;
  if (lateral) cols.push_back("upper_box_displacement_mm");
  if (vertical) cols.push_back("frame_compression_mm");
  if (add_on_)
    vtk.set_extra_frame_writer([this](const std::string& f, const std::string& stem, std::size_t k) {
      return add_on_->write_frame(f, stem, k);
    });
  std::unique_ptr<CsvWriter> csv;
  const std::string csv_path = folder + "/shear.csv";
  auto open_csv = [&](bool append) { csv = std::make_unique<CsvWriter>(csv_path, cols, append); };
  if (restarted) {
    // Nothing here touches the trajectory: the output counters come from the checkpoint, so
    // frames, rows and their contact records fall on the uninterrupted run's steps.
    cut_csv_back(csv_path, sim.step_count());
    if (has_output_state_) vtk.resume(output_state_, sim.time(), sim.step_count());
    if (state_.phase >= kPhaseShear) open_csv(true);
  } else {
    if (cfg_.preparation_friction >= 0.0 && state_.phase == kPhasePour && sim.step_count() == 0)
      sim.set_pair_friction(m_particle_, m_particle_, cfg_.preparation_friction);
    if (sim.step_count() == 0) {
      // A specimen from a data file is consolidated at once unless it is to settle first.
      if (!cfg_.specimen_data.empty() && !cfg_.specimen_settle && state_.phase == kPhasePour) start_consolidation(log);
      sim.setup();
      vtk.after_step(sim, true);
    }
  }
  auto checkpoint = [&](const std::string& path) {
    // Rows written so far go to disk first: a kill after the checkpoint must not lose rows
    // that precede it (the restart appends after them).
    vtk.flush();
    if (csv) csv->flush();
    const DemOutputState os = vtk.state();
    save_checkpoint(path, &os);
  };
  auto last_ckpt = std::chrono::steady_clock::now();
  auto t0 = std::chrono::steady_clock::now();
  auto last_line = t0;
  std::size_t step0 = sim.step_count();
  int rate_phase = state_.phase;  // the rate (and ETA) is measured within the current phase
  // Wall time and steps per phase, for the summary line at the end.
  std::array<double, 4> phase_wall{};
  std::array<std::size_t, 4> phase_steps{};
  const double dt = sim.dt();
  const std::size_t chunk = 1000;

  auto record = [&] {
    std::vector<double> row = csv_row();
    if (!spheres.empty()) {
      for (const auto& s : spheres) {
        const SphereMeasurement m = measure(s, sim.particles(), sim.contact_records());
        row.insert(row.end(), {m.void_ratio, m.stress[0] * 1e-3, m.stress[4] * 1e-3, m.stress[8] * 1e-3,
                               m.stress[2] * 1e-3});
      }
    }
    if (add_on_)
      for (double v : add_on_->csv_values()) row.push_back(v);
    if (lateral) row.push_back(upper_box_displacement() * 1e3);
    if (vertical) row.push_back(frame_compression() * 1e3);
    csv->row(row);
    csv->flush();
  };

  while (state_.phase != kPhaseDone) {
    if (stop && stop()) {
      checkpoint(ckpt);
      log << "direct_shear: stopped at t = " << sim.time() << " s; checkpoint " << ckpt
          << " (continue with --restart)" << std::endl;
      return false;
    }
    if (checkpoint_minutes > 0.0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - last_ckpt).count() > 60.0 * checkpoint_minutes) {
      checkpoint(ckpt);
      last_ckpt = std::chrono::steady_clock::now();
    }
    if (checkpoint_hook_ && checkpoint_hook_()) checkpoint(ckpt);
    std::size_t n = chunk;
    bool want_row = false, want_frame = false;
    if (state_.phase == kPhaseShear) {
      const double disp = shear_displacement();
      const double next = std::min({state_.next_record, state_.next_frame, cfg_.shear_displacement});
      const double steps = std::ceil((next - disp) / (cfg_.shear_velocity * dt) - 1e-9);
      n = static_cast<std::size_t>(std::max(1.0, std::min(steps, static_cast<double>(chunk))));
      const double after = disp + n * cfg_.shear_velocity * dt;
      want_row = after >= state_.next_record - 1e-12 || after >= cfg_.shear_displacement - 1e-12;
      want_frame = after >= state_.next_frame - 1e-12;
    }
    if (n > 1) sim.run(n - 1);
    if (want_row || want_frame) sim.request_contact_records();
    if (state_.phase != kPhaseShear) vtk.before_step(sim);
    sim.step();
    sim.check_state();
    if (state_.phase != kPhaseShear) vtk.after_step(sim);

    if (state_.phase == kPhasePour) {
      if (sim.step_count() % (10 * chunk) < chunk) check_containment();
      const double ke = sim.particles().kinetic_energy() / std::max<std::size_t>(n_mobile_, 1);
      const double t = sim.time() - state_.phase_start_time;
      if ((t > 0.02 && ke < cfg_.settle_kinetic_energy && top_particle_rests()) || t > cfg_.settle_time_max) {
        if (t > cfg_.settle_time_max)
          log << "direct_shear: warning: not settled after Preparation/settle time max = "
              << cfg_.settle_time_max << " s (kinetic energy " << ke << " J per particle)" << std::endl;
        start_consolidation(log);
      }
    } else if (state_.phase == kPhaseConsolidate) {
      check_containment();
      if (cfg_.spin_time > 0.0 && sim.time() - state_.phase_start_time < cfg_.spin_time) {
        // Layered spin, imposed at the end of every chunk of steps.
        ParticleData& q = sim.particles();
        const double h = cap_height() - z_bottom_face_;
        for (std::size_t i = 0; i < q.n_owned(); ++i) {
          if (q.fixed[i]) continue;
          const int layer = std::clamp(static_cast<int>(3.0 * (q.z[i] - z_bottom_face_) / h), 0, 2);
          q.set_omega(i, {layer == 0 ? cfg_.spin_rate : 0.0, layer == 1 ? cfg_.spin_rate : 0.0,
                          layer == 2 ? cfg_.spin_rate : 0.0});
        }
      }
      const double err = std::fabs(normal_stress() / cfg_.normal_stress - 1.0);
      const double t = sim.time() - state_.phase_start_time;
      const double ke = sim.particles().kinetic_energy() / std::max<std::size_t>(n_mobile_, 1);
      const bool dense = cfg_.target_void_ratio <= 0.0 || void_ratio() <= cfg_.target_void_ratio;
      if (t > cfg_.consolidation_time + cfg_.spin_time + cfg_.settle_time_max && !dense)
        throw SimulationError("the target void ratio " + std::to_string(cfg_.target_void_ratio) +
                              " was not reached: e = " + std::to_string(void_ratio()) +
                              " after consolidation (lower Preparation/preparation friction or raise the target)");
      const bool spun = t > cfg_.spin_time;
      if ((t > cfg_.consolidation_time && spun && err < 0.02 && ke < 10.0 * cfg_.settle_kinetic_energy && dense) ||
          t > cfg_.consolidation_time + cfg_.spin_time + cfg_.settle_time_max) {
        if (err >= 0.02)
          log << "direct_shear: warning: consolidation time ran out at sigma_n = "
              << normal_stress() * 1e-3 << " kPa (target " << cfg_.normal_stress * 1e-3
              << " kPa); raise Preparation/settle time max or servo max speed" << std::endl;
        save_checkpoint(folder + "/specimen.ckpt");
        if (cfg_.write_data_consolidated) write_specimen_data(folder + "/specimen.data");
        start_shear(log);
        profile_reference_ = positions_by_id(sim.particles());
        open_csv(false);
        sim.request_contact_records();
        sim.step();
        record();
        state_.next_record = cfg_.record_interval;
        vtk.write_frame(sim);
        state_.next_frame = cfg_.frame_interval;
      }
    } else if (state_.phase == kPhaseShear) {
      const double disp = shear_displacement();
      if (want_row) {
        check_containment();
        record();
        while (state_.next_record <= disp + 1e-12) state_.next_record += cfg_.record_interval;
      }
      if (want_frame) {
        vtk.write_frame(sim);
        while (state_.next_frame <= disp + 1e-12) state_.next_frame += cfg_.frame_interval;
      }
      while (state_.next_profile < cfg_.profile_at.size() && disp >= cfg_.profile_at[state_.next_profile] - 1e-12)
        write_profile(folder, state_.next_profile++);
      if (disp >= cfg_.shear_displacement - 1e-12) state_.phase = kPhaseDone;
    }

    const auto now = std::chrono::steady_clock::now();
    if (state_.phase != rate_phase) {
      phase_wall[static_cast<std::size_t>(rate_phase)] += std::chrono::duration<double>(now - t0).count();
      phase_steps[static_cast<std::size_t>(rate_phase)] += sim.step_count() - step0;
      rate_phase = state_.phase;
      step0 = sim.step_count();
      t0 = now;
    }
    if (out.progress_interval > 0.0 && std::chrono::duration<double>(now - last_line).count() > out.progress_interval) {
      last_line = now;
      const double wall = std::chrono::duration<double>(now - t0).count();
      const double rate = (sim.step_count() - step0) / std::max(wall, 1e-9);
      static const char* names[] = {"pour", "consolidate", "shear", "done"};
      log << std::fixed << std::setprecision(4) << "  " << names[state_.phase] << "  t = " << sim.time()
          << " s  step " << sim.step_count() << "  " << std::setprecision(0) << rate << " steps/s";
      if (state_.phase == kPhaseShear) {
        const double frac = shear_displacement() / cfg_.shear_displacement;
        const double remaining = (cfg_.shear_displacement - shear_displacement()) / (cfg_.shear_velocity * dt) / std::max(rate, 1e-9);
        log << std::setprecision(1) << "  " << 100.0 * frac << " % of the shear  ETA " << static_cast<long>(remaining) / 60 << " min "
            << static_cast<long>(remaining) % 60 << " s";
      } else {
        log << std::setprecision(3) << "  sigma_n " << normal_stress() * 1e-3 << " kPa";
      }
      log << std::defaultfloat << std::setprecision(6) << std::endl;
    }
  }
  if (csv) csv->flush();
  checkpoint(ckpt);
  if (cfg_.write_data_end) write_specimen_data(folder + "/sheared.data");
  static const char* stage[] = {"pour", "consolidation", "shear"};
  log << "direct_shear: wall time" << (restarted ? " of this restart" : "");
  for (std::size_t k = 0; k < 3; ++k)
    if (phase_steps[k] > 0)
      log << std::fixed << std::setprecision(1) << "  " << stage[k] << " " << phase_wall[k] << " s ("
          << phase_steps[k] << " steps, " << std::setprecision(0) << phase_steps[k] / std::max(phase_wall[k], 1e-9)
          << " steps/s)";
  log << std::defaultfloat << std::setprecision(6) << std::endl;
  return true;
}

}  // namespace dem
