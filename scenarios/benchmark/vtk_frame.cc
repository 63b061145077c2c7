// Output cost of one VTK frame on the confined 29,298-sphere case of shared/bench: the
// particles (.vtu) and the contact force network (.vtp, about 69,000 records) written by
// io/vtk_writer.h, against the time of one step of the same case.
//
//   vtk_frame_benchmark --bench DIR [--frames 5] [--out FOLDER]
//
// Builds the confined case (plane z = 0, cylinder r = 31.75 mm, top plane at the height of
// shared/bench/README.md; the physics of dem_benchmark), computes its forces with contact
// records, times 20 steps, then writes the frame `--frames` times into FOLDER (default: a
// fresh folder under /tmp; numbered files as in a run) and prints the median and every time, the file sizes, and the
// frame's cost in steps.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "dem/errors.h"
#include "dem/simulation.h"
#include "dem/time_step.h"
#include "io/data_file.h"
#include "io/vtk_writer.h"

namespace {

constexpr double kConfinedTop = 0.035478581202732;  // m (shared/bench/README.md)
constexpr double kCylinderRadius = 0.03175;         // m

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int run(const std::string& bench, int frames, std::string folder) {
  dem::MaterialTable materials;
  materials.add(dem::Material{"steel", 5.46e10, 0.3, 7780, 0.6, 0.0963, 0.0});
  dem::DataFileContents contents = dem::read_lammps_data(bench + "/confined29k.data.gz", 0, 0.05);
  dem::SimulationSettings s;
  s.dt = dem::choose_time_step(2.5e-7, 0.2, dem::rayleigh_time_step(contents.particles, materials));
  s.skin = 0.3e-3;
  dem::Simulation sim(std::move(contents.particles), std::move(materials), s);
  sim.add_wall(std::make_unique<dem::PlaneWall>("zplane", 0, dem::Vec3{0, 0, 0}, dem::Vec3{0, 0, 1}));
  sim.add_wall(std::make_unique<dem::CylinderWall>("zcylinder", 0, 0.0, 0.0, kCylinderRadius));
  sim.add_wall(std::make_unique<dem::PlaneWall>("ztop", 0, dem::Vec3{0, 0, kConfinedTop}, dem::Vec3{0, 0, -1}));
  sim.setup();
  constexpr int kSteps = 20;
  const auto t0 = std::chrono::steady_clock::now();
  sim.run(kSteps - 1);
  sim.request_contact_records();
  sim.step();
  const double step = seconds_since(t0) / kSteps;

  if (folder.empty()) folder = "/tmp/vtk_frame_benchmark_" + std::to_string(::getpid());
  if (std::filesystem::exists(folder))
    throw dem::InputError("--out " + folder + ": the folder exists; give a new one (nothing is overwritten)");
  std::filesystem::create_directories(folder);
  // Numbered files, as a run writes them (each frame a new file).
  auto name = [&](const char* stem, int k, const char* ext) {
    return folder + "/" + stem + "_" + std::to_string(k) + "." + ext;
  };
  std::string pv, cv;
  std::vector<double> tp, tc;
  for (int k = 0; k < frames; ++k) {
    pv = name("particles", k, "vtu");
    cv = name("contacts", k, "vtp");
    auto a = std::chrono::steady_clock::now();
    dem::write_particles_vtu(pv, sim.particles());
    tp.push_back(seconds_since(a));
    a = std::chrono::steady_clock::now();
    dem::write_contacts_vtp(cv, sim.contact_records());
    tc.push_back(seconds_since(a));
  }
  std::cout << "particles            " << sim.particles().n_owned() << " (" << std::filesystem::file_size(pv)
            << " bytes)\ncontact records      " << sim.contact_records().size() << " ("
            << std::filesystem::file_size(cv) << " bytes)\nstep                 " << step * 1e3 << " ms\n";
  auto report = [&](const char* what, const std::vector<double>& t) {
    std::cout << what << median(t) * 1e3 << " ms median (";
    for (std::size_t k = 0; k < t.size(); ++k) std::cout << (k ? " " : "") << t[k] * 1e3;
    std::cout << ")\n";
  };
  report("particles .vtu       ", tp);
  report("contacts .vtp        ", tc);
  const double frame = median(tp) + median(tc);
  std::cout << "frame                " << frame * 1e3 << " ms = " << frame / step << " steps\n"
            << "files in             " << folder << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string bench, folder;
  int frames = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bench" && i + 1 < argc) bench = argv[++i];
    else if (a == "--frames" && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (a == "--out" && i + 1 < argc) folder = argv[++i];
    else {
      std::cerr << "usage: vtk_frame_benchmark --bench DIR [--frames N>0] [--out NEW_FOLDER]\n";
      return 2;
    }
  }
  if (bench.empty() || frames < 1) {
    std::cerr << "usage: vtk_frame_benchmark --bench DIR [--frames N>0] [--out NEW_FOLDER]\n";
    return 2;
  }
  try {
    return run(bench, frames, folder);
  } catch (const dem::InputError& e) {
    std::cerr << "vtk_frame_benchmark: " << e.what() << "\n";
    return 2;
  }
}
