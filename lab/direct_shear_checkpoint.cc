// Checkpoints of the direct shear test (lab/direct_shear.h): the phase state, the parameter
// hash that identifies a run's checkpoints, the add-on's recorded entries, and the archive's
// payload.
#include <iomanip>
#include <sstream>

#include "dem/binary_io.h"
#include "lab/direct_shear.h"
#include "lab/direct_shear_detail.h"

namespace dem {

using direct_shear_detail::require;

std::string DirectShearState::serialise() const {
  std::ostringstream o;
  o << std::setprecision(17) << phase << ' ' << phase_start_time << ' ' << shear_start_x << ' '
    << next_record << ' ' << next_frame << ' ' << next_profile << ' ' << initial_void_ratio << ' '
    << cap_start_z;
  if (phase == 1 && bear_time >= 0.0) o << " bears " << bear_time << ' ' << consolidation_limit;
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
    if (tag == "bears") {
      in >> st.bear_time >> st.consolidation_limit;
    } else if (tag == "upper_box") {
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

namespace {
// The bytes fed into the parameter hash, in the order of the versions whose checkpoints must
// still load: each value's object representation, a string as its size then its characters.
struct HashBytes {
  std::string b;
  template <class T>
  void put(const T& v) {
    b.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void put_string(const std::string& t) {
    put(t.size());
    b += t;
  }
  void put_mesh(const TriangleMesh& m) {
    put(m.vertices.size());
    for (const Vec3& v : m.vertices) put(v);
    put(m.triangles.size());
    for (const auto& t : m.triangles) put(t);
  }
  void put_material(const Material& m) {
    put_string(m.name);
    for (double v : {m.youngs_modulus, m.poisson_ratio, m.density, m.restitution, m.friction, m.rolling_friction}) put(v);
  }
};

// The configuration's numbers and names that shape the trajectory, and the time step.
void hash_configuration(HashBytes& h, const DirectShearConfig& c, double dt) {
  for (double v : {c.diameter, c.height, c.ring_gap, c.ring_wall, c.cap_clearance, c.ring_lateral_stiffness,
                   c.upper_box_mass, c.frame_stiffness, c.cloud_height_factor, c.time_step, c.safety_factor,
                   c.preparation_friction, c.settle_time_max, c.settle_kinetic_energy, c.normal_stress,
                   c.consolidation_time, c.target_void_ratio, c.spin_time, c.spin_rate, c.servo_gain,
                   c.servo_max_speed, c.cap_tilt_stiffness, c.cap_tilt_damping, c.cap_mass, c.cap_thickness,
                   c.shear_velocity, c.shear_displacement, c.record_interval, c.frame_interval,
                   c.measurement_radius, dt})
    h.put(v);
  h.put(c.n_particles);
  h.put(c.seed);
  h.put(static_cast<int>(c.contact.rolling));
  // Gravity, skin and sort interval only when changed: the hash of a run at the defaults is
  // that of the versions before they were read.
  const DirectShearConfig defaults;
  if (norm(c.gravity - defaults.gravity) != 0.0 || c.skin != defaults.skin ||
      c.sort_interval != defaults.sort_interval) {
    h.put(c.gravity);
    h.put(c.skin);
    h.put(c.sort_interval);
  }
  if (c.preparation_friction_until != defaults.preparation_friction_until) h.put_string(c.preparation_friction_until);
  h.put_string(c.top_plate);
  h.put_string(c.bottom_plate);
  h.put_string(c.cap_tilt);
  h.put(c.diameters.size());
  for (double d : c.diameters) h.put(d);
  h.put(c.profile_at.size());
  for (double d : c.profile_at) h.put(d);
  h.put_material(c.particle);
  h.put_material(c.box);
  h.put_material(c.plate);
}

}  // namespace

// A specimen from a data file: its spheres as placed (and how the run starts), so that a
// checkpoint of another file's specimen is refused.
std::string direct_shear_detail::specimen_hash_bytes(const DirectShearConfig& c, const ParticleData& p) {
  HashBytes h;
  h.put_string(c.specimen_data);
  h.put(c.specimen_settle);
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    for (double v : {p.x[i], p.y[i], p.z[i], p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i], p.wz[i], p.radius[i], p.mass[i]})
      h.put(v);
  return h.b;
}

std::uint64_t DirectShear::compute_parameter_hash() const {
  // Everything that shapes the trajectory: the configuration's numbers, the materials, the
  // generated plate surfaces (type, sizes, STL content) and the time step.
  HashBytes h;
  hash_configuration(h, cfg_, sim_->dt());
  for (const PlateGeometry* g : {&top_, &bottom_}) {
    h.put_mesh(g->mesh);
    h.put(g->ball_centres.size());
    for (const Vec3& v : g->ball_centres) h.put(v);
    h.put(g->ball_radius);
  }
  // The add-on's entries (the compliant boundary's) only with an add-on: a rigid-boundary run
  // keeps the hash of the versions before they were hashed.
  if (add_on_)
    for (const auto& [entry, value] : add_on_->parameters()) {
      h.put_string(entry);
      h.put_string(value);
    }
  if (!cfg_.specimen_data.empty()) h.b += specimen_hash_;
  const auto additions = cfg_.hashed_additions(), defaults = DirectShearConfig{}.hashed_additions();
  for (std::size_t k = 0; k < additions.size(); ++k)
    if (additions[k].second != defaults[k].second) {
      h.put_string(additions[k].first);
      h.put(additions[k].second);
    }
  return fnv1a64(h.b);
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
  // Payload: the engine's state (the upper box among its bodies), then the procedure's: phase
  // state, the displacement profile's reference positions, the output counters (frames, next
  // frame and row times) and the add-on's state.
  std::ostringstream o(std::ios::binary);
  sim_->save_state(o);
  bin::put_string(o, st.serialise());
  bin::put_array(o, profile_reference_);
  const std::uint8_t has_output = output != nullptr;
  bin::put(o, has_output);
  bin::put(o, output ? *output : DemOutputState{});
  const std::uint8_t has_add_on = add_on_ != nullptr;
  bin::put(o, has_add_on);
  bin::put_string(o, add_on_ ? add_on_->save_state() : std::string());
  if (add_on_) bin::put_string(o, entries_text(add_on_->parameters()));
  // Distributed: the simulation's state is gathered (portable) on rank 0, which writes.
  if (sim_->domain().rank() == 0) write_checkpoint(path, identity(), o.str());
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
  // A specimen taken before the shear is consolidated again at this run's normal stress; with
  // the preparation friction held until the shear, that consolidation holds it too (as the run
  // that prepared the specimen did), else the loose fabric it kept would collapse here.
  if (state_.phase < kPhaseShear && cfg_.preparation_friction >= 0.0 && cfg_.preparation_friction_until == "shear")
    sim.set_pair_friction(m_particle_, m_particle_, cfg_.preparation_friction);
  set_normal_stress(cfg_.normal_stress);
  if (state_.phase >= kPhaseConsolidate) set_cap_tilt();
}

}  // namespace dem
