#pragma once
// Output of a DEM run: VTK frames (particles, contact network, walls) as .pvd time series,
// a CSV time series, and progress lines for long runs.
#include <chrono>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "io/csv_writer.h"
#include "io/parameters.h"
#include "dem/simulation.h"
#include "io/vtk_writer.h"

namespace dem {

// Creates `folder` if needed. Throws InputError if it exists, is not empty and overwrite is
// false, so that earlier results are never silently replaced.
void prepare_output_folder(const std::string& folder, bool overwrite);

// Triangulated picture of a wall for output: a mesh wall's own mesh; a plane as a square
// patch covering `extent_lo`..`extent_hi`; a cylinder as a tube of that height.
TriangleMesh wall_surface(const Wall& w, const Vec3& extent_lo, const Vec3& extent_hi);

class DemOutput {
 public:
  // prefix starts the names of the series and frame files (e.g. "restart1_").
  DemOutput(const std::string& folder, const OutputParameters& params,
            const std::string& prefix = "");

  // Writes a CSV row and/or a VTK frame when their interval has elapsed (or force = true).
  // Call before each step with the simulation's state; requests contact records ahead of a
  // frame so that the force network is written with it.
  void before_step(Simulation& sim);
  void after_step(Simulation& sim, bool force = false);
  void write_frame(Simulation& sim);
  void write_csv_row(const Simulation& sim);
  std::size_t n_frames() const { return frame_; }
  // Called by each write_frame with the folder and a stem "vtk/<prefix>" to begin file names
  // with, and the frame number; the datasets it writes and returns (paths relative to the
  // folder) join the frame in scene.pvd.
  using ExtraFrameWriter = std::function<std::vector<std::string>(
      const std::string& folder, const std::string& stem, std::size_t frame)>;
  void set_extra_frame_writer(ExtraFrameWriter w) { extra_ = std::move(w); }
  const std::string& folder() const { return folder_; }

 private:
  bool frame_due(double t) const;
  std::string folder_;
  OutputParameters params_;
  std::string prefix_;
  PvdSeries particles_pvd_, contacts_pvd_, walls_pvd_, scene_pvd_;
  std::unique_ptr<CsvWriter> csv_;
  double next_frame_ = 0.0, next_row_ = 0.0;
  std::size_t frame_ = 0;
  Vec3 extent_lo_, extent_hi_;
  bool extent_set_ = false;
  ExtraFrameWriter extra_;
};

// Prints "  37.5 %  t = 0.1875 s  step 750000  152340 steps/s  ETA 0:00:27" at most every
// `interval` wall-clock seconds.
class ProgressReporter {
 public:
  ProgressReporter(std::ostream& out, double interval_s, double end_time);
  void update(double sim_time, std::size_t step);
  void finish(double sim_time, std::size_t step);

 private:
  std::ostream& out_;
  double interval_, end_time_;
  std::chrono::steady_clock::time_point start_, last_;
  std::size_t start_step_ = 0;
  bool started_ = false;
};

// Steps until end_time, writing output and progress, and checking the state for NaN every
// check_interval steps (SimulationError on failure). A final CSV row and frame are written.
void run_until(Simulation& sim, double end_time, DemOutput* out, ProgressReporter* progress,
               std::size_t check_interval = 1000);

}  // namespace dem
