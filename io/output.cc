#include "io/output.h"

#include "io/number_format.h"
#include "dem/constants.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <sstream>

#include "dem/errors.h"
#include "io/checkpoint.h"

namespace dem {

namespace fs = std::filesystem;

namespace {

std::string numbered(const std::string& stem, std::size_t k, const char* ext) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s_%06zu.%s", stem.c_str(), k, ext);
  return buf;
}
}  // namespace

void prepare_output_folder(const std::string& folder, bool overwrite) {
  std::error_code ec;
  if (fs::exists(folder, ec)) {
    if (!fs::is_directory(folder, ec))
      throw InputError("Output/folder = '" + folder + "' exists and is not a folder");
    if (!fs::is_empty(folder, ec) && !overwrite)
      throw InputError("Output/folder = '" + folder +
                       "' is not empty; choose another folder or set 'overwrite = true' in "
                       "subsection Output");
    if (overwrite) remove_run_outputs(folder);
  } else {
    fs::create_directories(folder, ec);
    if (ec) throw InputError("Output/folder = '" + folder + "': cannot create: " + ec.message());
  }
}

namespace {
// The names the executables give their outputs in the top of a folder (and of a per-stress
// sigma_* sub-folder), each also with ".tmp" (the temporary of an atomic write).
bool is_run_output_name(const std::string& name) {
  static const char* const kNames[] = {
      // every DEM run: the time series and the .pvd collections (io/output.cc)
      "timeseries.csv", "particles.pvd", "contacts.pvd", "walls.pvd", "scene.pvd", "parameters.prm",
      // direct_shear
      "shear.csv", "checkpoint.ckpt", "specimen.ckpt", "geometry.vtp", "specimen.data", "sheared.data",
      "mohr_coulomb.txt", "summary.txt", "diagnosis.txt",
      // characterize
      "curve.csv", "fit.csv", "fit_summary.csv", "shape.csv", "hertz_fit.png",
      // diagnose
      "gaps.csv", "report.md", "hidden.csv", "blind.md", "blind_cases.csv", "plot_manifest.csv", "plot.log"};
  std::string n = name;
  const std::string tmp = ".tmp";
  if (n.size() > tmp.size() && n.compare(n.size() - tmp.size(), tmp.size(), tmp) == 0) n.resize(n.size() - tmp.size());
  for (const char* k : kNames)
    if (n == k) return true;
  // diagnose's curves per normal stress: baseline_<stress>kPa.csv, best_<stress>kPa.csv
  for (const char* prefix : {"baseline_", "best_"}) {
    const std::string stem = prefix, tail = "kPa.csv";
    if (n.size() > stem.size() + tail.size() && n.rfind(stem, 0) == 0 &&
        n.compare(n.size() - tail.size(), tail.size(), tail) == 0 &&
        n.find_first_not_of("0123456789.e+-", stem.size()) == n.size() - tail.size())
      return true;
  }
  return false;
}

// A frame in vtk/: <stem>_<number>.vtu, .vtp, .pvtu or .pvtp (and its temporary); the pieces
// of a distributed run's frame are <stem>_p<rank>_<number>.vtu / .vtp.
bool is_frame_name(const std::string& name) {
  std::string n = name;
  if (n.size() > 4 && n.compare(n.size() - 4, 4, ".tmp") == 0) n.resize(n.size() - 4);
  const std::size_t dot = n.rfind('.');
  if (dot == std::string::npos) return false;
  const std::string ext = n.substr(dot);
  if (ext != ".vtu" && ext != ".vtp" && ext != ".pvtu" && ext != ".pvtp") return false;
  const std::size_t us = n.rfind('_', dot);
  if (us == std::string::npos || us + 1 >= dot) return false;
  return n.find_first_not_of("0123456789", us + 1) == dot;
}

std::size_t remove_outputs(const fs::path& folder, bool frames) {
  std::size_t removed = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) {
    const fs::path p = e.path();
    const std::string name = p.filename().string();
    if (e.is_directory(ec)) {
      if (frames) continue;  // nothing of a run's below vtk/
      if (name == "vtk" || name.rfind("sigma_", 0) == 0) {
        removed += remove_outputs(p, name == "vtk");
        fs::remove(p, ec);  // only if nothing else is left in it
      }
    } else if (frames ? is_frame_name(name) : is_run_output_name(name)) {
      if (!fs::remove(p, ec) || ec)
        throw InputError("Output/folder = '" + folder.string() + "': cannot remove the earlier run's '" + name +
                         "' (overwrite = true): " + ec.message());
      ++removed;
    }
  }
  return removed;
}
}  // namespace

std::size_t remove_run_outputs(const std::string& folder) { return remove_outputs(folder, false); }

std::size_t cut_csv_back(const std::string& path, std::size_t max_step) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return 0;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  std::string kept;
  std::size_t rows = 0, pos = 0;
  bool header = true;
  while (pos < text.size()) {
    const std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) break;  // an unterminated last line: a row cut by a kill
    const std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    if (header) {
      kept += line + "\n";
      header = false;
      continue;
    }
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank line
    const std::size_t comma = line.find(',');
    const std::string first = line.substr(0, comma);
    char* stop = nullptr;
    const double step = std::strtod(first.c_str(), &stop);
    if (stop == first.c_str() || *stop != '\0' || !std::isfinite(step)) continue;  // not a row
    if (step > static_cast<double>(max_step)) break;  // rows are in step order
    kept += line + "\n";
    ++rows;
  }
  if (kept != text) write_file_atomically(path, kept);
  return rows;
}

std::vector<PvdEntry> cut_pvd_back(const std::string& path, double max_time) {
  std::vector<PvdEntry> entries;
  std::ifstream in(path);
  if (!in) return entries;
  auto attribute = [](const std::string& line, const std::string& key, std::string& value) {
    const std::size_t k = line.find(" " + key + "=\"");
    if (k == std::string::npos) return false;
    const std::size_t b = k + key.size() + 3, e = line.find('"', b);
    if (e == std::string::npos) return false;
    value = line.substr(b, e - b);
    return true;
  };
  for (std::string line; std::getline(in, line);) {
    if (line.find("<DataSet") == std::string::npos) continue;
    std::string t, part, file;
    if (!attribute(line, "timestep", t) || !attribute(line, "part", part) || !attribute(line, "file", file)) continue;
    char* stop = nullptr;
    const double time = std::strtod(t.c_str(), &stop);
    if (stop == t.c_str() || !(time <= max_time)) continue;
    entries.push_back({time, file, std::atoi(part.c_str())});
  }
  return entries;
}

TriangleMesh wall_surface(const Wall& w, const Vec3& lo, const Vec3& hi) {
  if (const auto* m = dynamic_cast<const MeshWall*>(&w)) return m->mesh();
  std::vector<std::array<Vec3, 3>> soup;
  if (const auto* pl = dynamic_cast<const PlaneWall*>(&w)) {
    const Vec3 n = pl->normal();
    const Vec3 a = std::fabs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const Vec3 t1 = cross(n, a) / norm(cross(n, a)), t2 = cross(n, t1);
    const Vec3 mid = (lo + hi) * 0.5;
    const Vec3 centre = mid - n * dot(mid - pl->point(), n);  // projection onto the plane
    const double half = 0.5 * norm(hi - lo) + 1e-3;
    constexpr int kCells = 16;
    const double hcell = 2.0 * half / kCells;
    for (int i = 0; i < kCells; ++i)
      for (int j = 0; j < kCells; ++j) {
        const Vec3 o = centre + t1 * (-half + i * hcell) + t2 * (-half + j * hcell);
        const Vec3 p0 = o, p1 = o + t1 * hcell, p2 = o + t1 * hcell + t2 * hcell, p3 = o + t2 * hcell;
        soup.push_back({p0, p1, p2});
        soup.push_back({p0, p2, p3});
      }
  } else if (const auto* cy = dynamic_cast<const CylinderWall*>(&w)) {
    constexpr int kSeg = 64, kRings = 8;
    const double z0 = lo.z, z1 = hi.z;
    const Vec3 ax = cy->axis_point();
    const double r = cy->radius();
    for (int k = 0; k < kSeg; ++k) {
      const double a0 = 2 * kPi * k / kSeg, a1 = 2 * kPi * (k + 1) / kSeg;
      for (int l = 0; l < kRings; ++l) {
        const double za = z0 + (z1 - z0) * l / kRings, zb = z0 + (z1 - z0) * (l + 1) / kRings;
        const Vec3 p0{ax.x + r * std::cos(a0), ax.y + r * std::sin(a0), za};
        const Vec3 p1{ax.x + r * std::cos(a1), ax.y + r * std::sin(a1), za};
        const Vec3 p2{ax.x + r * std::cos(a1), ax.y + r * std::sin(a1), zb};
        const Vec3 p3{ax.x + r * std::cos(a0), ax.y + r * std::sin(a0), zb};
        soup.push_back({p0, p2, p1});
        soup.push_back({p0, p3, p2});
      }
    }
  }
  return TriangleMesh::from_soup(soup, 1e-12);
}

DemOutput::DemOutput(const std::string& folder, const OutputParameters& params,
                     const std::string& prefix)
    : folder_(folder),
      params_(params),
      prefix_(prefix),
      particles_pvd_(folder + "/" + prefix + "particles.pvd"),
      contacts_pvd_(folder + "/" + prefix + "contacts.pvd"),
      walls_pvd_(folder + "/" + prefix + "walls.pvd"),
      scene_pvd_(folder + "/" + prefix + "scene.pvd") {
  fs::create_directories(folder + "/vtk");
}

bool DemOutput::frame_due(double t) const {
  return params_.vtk_interval > 0.0 && t >= next_frame_ - 1e-12 * std::max(1.0, t);
}

void DemOutput::before_step(Simulation& sim) {
  // The force computation of the coming step produces the state written after it (the
  // records also make a distributed run sum the walls' per-triangle loads for the frame).
  if (frame_due(sim.time() + sim.dt())) sim.request_contact_records();
}

void DemOutput::after_step(Simulation& sim, bool force) {
  const double t = sim.time();
  if (force || params_.csv_interval <= 0.0 || t >= next_row_ - 1e-12 * std::max(1.0, t)) {
    write_csv_row(sim);
    while (params_.csv_interval > 0.0 && next_row_ <= t + 1e-12 * std::max(1.0, t))
      next_row_ += params_.csv_interval;
  }
  if (force || frame_due(t)) {
    write_frame(sim);
    while (params_.vtk_interval > 0.0 && next_frame_ <= t + 1e-12 * std::max(1.0, t))
      next_frame_ += params_.vtk_interval;
  }
}

DemOutputState DemOutput::state() const {
  DemOutputState s;
  s.frames = frame_;
  s.next_frame = next_frame_;
  s.next_row = next_row_;
  s.extent_lo = extent_lo_;
  s.extent_hi = extent_hi_;
  s.extent_set = extent_set_;
  return s;
}

void DemOutput::resume(const DemOutputState& s, double time, std::size_t step, bool files) {
  frame_ = static_cast<std::size_t>(s.frames);
  next_frame_ = s.next_frame;
  next_row_ = s.next_row;
  extent_lo_ = s.extent_lo;
  extent_hi_ = s.extent_hi;
  extent_set_ = s.extent_set;
  if (!files) return;
  // The frames written after the checkpoint (by the run that was stopped or killed later) are
  // dropped from the series; their files are written again under the same names.
  for (PvdSeries* series : {&particles_pvd_, &contacts_pvd_, &walls_pvd_, &scene_pvd_}) {
    const char* name = series == &particles_pvd_ ? "particles.pvd"
                       : series == &contacts_pvd_ ? "contacts.pvd"
                       : series == &walls_pvd_    ? "walls.pvd"
                                                  : "scene.pvd";
    for (const PvdEntry& e : cut_pvd_back(folder_ + "/" + prefix_ + name, time)) series->add(e.time, e.file, e.part);
  }
  const std::string csv = folder_ + "/" + prefix_ + "timeseries.csv";
  cut_csv_back(csv, step);
  append_csv_ = static_cast<bool>(std::ifstream(csv));
}

void DemOutput::write_csv_row(const Simulation& sim) {
  if (!csv_ && sim.domain().rank() == 0) {
    std::vector<std::string> cols = {"step", "time_s", "kinetic_energy_J", "contacts",
                                     "wall_contacts", "coordination_number"};
    for (std::size_t k = 0; k < sim.n_walls(); ++k) {
      const std::string& n = sim.wall(k).name();
      for (const char* c : {"_fx_N", "_fy_N", "_fz_N"}) cols.push_back(n + c);
    }
    csv_ = std::make_unique<CsvWriter>(folder_ + "/" + prefix_ + "timeseries.csv", cols, append_csv_);
  }
  // Distributed: the sums are collective; rank 0 writes.
  const double kinetic_energy = sim.kinetic_energy();
  if (sim.domain().rank() != 0) return;
  std::vector<double> row = {static_cast<double>(sim.step_count()), sim.time(), kinetic_energy,
                             static_cast<double>(sim.statistics().pair_contacts),
                             static_cast<double>(sim.statistics().wall_contacts),
                             sim.coordination_number()};
  for (std::size_t k = 0; k < sim.n_walls(); ++k) {
    const Vec3 f = sim.wall(k).force();
    row.insert(row.end(), {f.x, f.y, f.z});
  }
  csv_->row(row);
  if (sim.step_count() % 64 == 0) csv_->flush();
}

namespace {
// The pieces' names of a frame written by `size` processes: <stem>_p<rank>_<frame>.<ext>.
std::vector<std::string> piece_names(const std::string& stem, std::size_t frame, int size, const char* ext) {
  std::vector<std::string> names;
  for (int r = 0; r < size; ++r) names.push_back(numbered(stem + "_p" + std::to_string(r), frame, ext));
  return names;
}
}  // namespace

void DemOutput::write_frame(Simulation& sim) {
  // Distributed, every process writes its owned particles and its contact records as one
  // piece of the frame (<stem>_p<rank>_<n>.vtu / .vtp), and rank 0 the summary (.pvtu /
  // .pvtp) that the .pvd series list, the walls, and the extra datasets. Only the wall
  // contacts travel, to rank 0, for the primitive walls' picture.
  Domain& dom = sim.domain();
  const bool pieces = dom.distributed();
  const int rank = dom.rank();
  ParticleData gathered;
  if (!pieces) gathered = sim.gather_particles();
  const ParticleData& p = pieces ? sim.particles() : gathered;
  const std::vector<ContactForceRecord>& mine = sim.contact_records();
  const double t = sim.time();
  if (!extent_set_) {
    // The picture of plane and cylinder walls covers the particles' initial extent.
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (std::size_t i = 0; i < p.n_owned(); ++i) {
      const Vec3 x = p.position(i);
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], x[k]);
        hi[k] = std::max(hi[k], x[k]);
      }
    }
    if (pieces)
      for (int k = 0; k < 3; ++k) {
        lo[k] = -dom.max(-lo[k]);
        hi[k] = dom.max(hi[k]);
      }
    extent_lo_ = {lo[0], lo[1], lo[2]};
    extent_hi_ = {hi[0], hi[1], hi[2]};
    if (lo[0] > hi[0]) extent_lo_ = extent_hi_ = Vec3{};  // no particle anywhere
    extent_lo_.z = std::min(extent_lo_.z, 0.0);
    extent_set_ = true;
  }
  const char* pext = pieces ? "pvtu" : "vtu";
  const std::string pf = "vtk/" + numbered(prefix_ + "particles", frame_, pext);
  if (pieces) {
    const auto names = piece_names(prefix_ + "particles", frame_, dom.size(), "vtu");
    write_particles_vtu(folder_ + "/vtk/" + names[static_cast<std::size_t>(rank)], p);
    if (rank == 0) write_particles_pvtu(folder_ + "/" + pf, names);
  } else {
    write_particles_vtu(folder_ + "/" + pf, p);
  }
  const std::vector<std::string> contact_pieces =
      pieces ? piece_names(prefix_ + "contacts", frame_, dom.size(), "vtp") : std::vector<std::string>{};
  if (params_.write_contacts) {
    // The mean normal force of the sphere contacts (of all processes) for the filter.
    double sums[2] = {0.0, 0.0};
    for (const auto& r : mine)
      if (r.wall < 0) {
        sums[0] += norm(r.normal_force);
        sums[1] += 1.0;
      }
    dom.sum(sums, 2);
    const double mean = sums[1] > 0.0 ? sums[0] / sums[1] : 0.0;
    std::vector<ContactForceRecord> recs;
    for (const auto& r : mine)
      if (r.wall < 0 && (!params_.contacts_above_mean_only || norm(r.normal_force) > mean)) recs.push_back(r);
    write_contacts_vtp(folder_ + "/vtk/" + (pieces ? contact_pieces[static_cast<std::size_t>(rank)]
                                                     : numbered(prefix_ + "contacts", frame_, "vtp")),
                       recs);
  }
  // Collective: after it every piece of this frame is on disk.
  const std::vector<ContactForceRecord> records = sim.gather_contact_records(true);
  if (rank != 0) {
    ++frame_;
    return;
  }
  particles_pvd_.add(t, pf);
  scene_pvd_.add(t, pf, 0);
  int part = 1;
  if (params_.write_contacts) {
    const std::string cf = "vtk/" + numbered(prefix_ + "contacts", frame_, pieces ? "pvtp" : "vtp");
    if (pieces) write_contacts_pvtp(folder_ + "/" + cf, contact_pieces);
    contacts_pvd_.add(t, cf);
    scene_pvd_.add(t, cf, part++);
  }
  for (std::size_t k = 0; k < sim.n_walls(); ++k) {
    const Wall& w = sim.wall(k);
    const TriangleMesh surf = wall_surface(w, extent_lo_, extent_hi_);
    std::vector<Vec3> tf;
    if (const auto* m = dynamic_cast<const MeshWall*>(&w)) {
      tf = m->triangle_forces();
    } else if (!records.empty()) {
      // Primitive walls: each recorded contact's load goes to the nearest drawn triangle.
      tf.assign(surf.n_triangles(), Vec3{});
      std::vector<Vec3> centroid(surf.n_triangles());
      for (std::size_t t2 = 0; t2 < surf.n_triangles(); ++t2)
        centroid[t2] = (surf.vertex(t2, 0) + surf.vertex(t2, 1) + surf.vertex(t2, 2)) / 3.0;
      for (const auto& r : records) {
        if (r.wall != static_cast<int>(k)) continue;
        std::size_t best = 0;
        double bd = 1e300;
        for (std::size_t t2 = 0; t2 < centroid.size(); ++t2) {
          const double d = norm2(centroid[t2] - r.b);
          if (d < bd) { bd = d; best = t2; }
        }
        tf[best] -= r.normal_force + r.tangential_force;
      }
    }
    std::string safe = w.name();
    std::replace_if(safe.begin(), safe.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); }, '_');
    const std::string wf = "vtk/" + numbered(prefix_ + "wall_" + safe, frame_, "vtp");
    write_mesh_vtp(folder_ + "/" + wf, surf, tf);
    walls_pvd_.add(t, wf, static_cast<int>(k));
    scene_pvd_.add(t, wf, part++);
  }
  if (extra_)
    for (const std::string& f : extra_(folder_, "vtk/" + prefix_, frame_)) scene_pvd_.add(t, f, part++);
  if (csv_) csv_->flush();
  ++frame_;
}

ProgressReporter::ProgressReporter(std::ostream& out, double interval_s, double end_time)
    : out_(out), interval_(interval_s), end_time_(end_time) {}

void ProgressReporter::update(double sim_time, std::size_t step) {
  const auto now = std::chrono::steady_clock::now();
  if (!started_) {
    start_ = last_ = now;
    start_step_ = step;
    started_ = true;
    return;
  }
  if (interval_ <= 0.0 || std::chrono::duration<double>(now - last_).count() < interval_) return;
  last_ = now;
  const double wall = std::chrono::duration<double>(now - start_).count();
  const double rate = (step - start_step_) / std::max(wall, 1e-9);
  const double frac = end_time_ > 0.0 ? std::min(1.0, sim_time / end_time_) : 1.0;
  const double eta = frac > 0.0 ? wall * (1.0 - frac) / frac : 0.0;
  out_ << std::fixed << std::setprecision(1) << std::setw(6) << 100.0 * frac << " %  t = "
       << std::setprecision(5) << sim_time << " s  step " << step << "  "
       << std::setprecision(0) << rate << " steps/s  ETA " << clock(eta) << std::endl;
  out_.unsetf(std::ios::floatfield);
}

std::string ProgressReporter::clock(double seconds) { return format_duration(seconds); }

void ProgressReporter::begin_phase(std::size_t phase, std::size_t step) {
  const auto now = std::chrono::steady_clock::now();
  if (in_phase_) {
    if (phase_wall_.size() <= phase_) {
      phase_wall_.resize(phase_ + 1, 0.0);
      phase_steps_.resize(phase_ + 1, 0);
    }
    phase_wall_[phase_] += std::chrono::duration<double>(now - phase_start_).count();
    phase_steps_[phase_] += step - phase_step_;
  } else {
    last_ = now;  // the first line comes one interval after the run's start
    in_phase_ = true;
  }
  phase_ = phase;
  phase_step_ = step;
  phase_start_ = now;
}

void ProgressReporter::phase_line(const std::string& label, double sim_time, std::size_t step,
                                  const std::function<std::string(double rate)>& detail) {
  const auto now = std::chrono::steady_clock::now();
  if (interval_ <= 0.0 || std::chrono::duration<double>(now - last_).count() <= interval_) return;
  last_ = now;
  const double wall = std::chrono::duration<double>(now - phase_start_).count();
  const double rate = (step - phase_step_) / std::max(wall, 1e-9);
  out_ << std::fixed << std::setprecision(4) << "  " << label << "  t = " << sim_time << " s  step " << step
       << "  " << std::setprecision(0) << rate << " steps/s" << std::defaultfloat << std::setprecision(6)
       << (detail ? detail(rate) : std::string()) << std::endl;
}

std::string ProgressReporter::phase_times(const std::vector<std::string>& names) const {
  std::ostringstream o;
  o << std::fixed;
  for (std::size_t k = 0; k < names.size() && k < phase_steps_.size(); ++k)
    if (phase_steps_[k] > 0)
      o << std::setprecision(1) << "  " << names[k] << " " << phase_wall_[k] << " s (" << phase_steps_[k]
        << " steps, " << std::setprecision(0) << phase_steps_[k] / std::max(phase_wall_[k], 1e-9) << " steps/s)";
  return o.str();
}

void ProgressReporter::finish(double sim_time, std::size_t step) {
  const double wall =
      started_ ? std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count() : 0.0;
  out_ << "done: t = " << sim_time << " s, " << step << " steps in " << std::setprecision(3)
       << wall << " s" << std::endl;
}

void run_until(Simulation& sim, double end_time, DemOutput* out, ProgressReporter* progress,
               std::size_t check_interval) {
  if (out && sim.step_count() == 0) {
    sim.setup();
    out->after_step(sim, true);
  }
  const double eps = 1e-9 * sim.dt();
  while (sim.time() + 0.5 * sim.dt() < end_time + eps) {
    const bool last = sim.time() + 1.5 * sim.dt() >= end_time + eps;
    if (out) {
      out->before_step(sim);
      if (last) sim.request_contact_records();
    }
    sim.step();
    if (out) out->after_step(sim, last);
    if (progress) progress->update(sim.time(), sim.step_count());
    if (check_interval && sim.step_count() % check_interval == 0) sim.check_state();
  }
  sim.check_state();
}

}  // namespace dem
