// overwrite = true: the clean-up of an output folder removes the files a run writes and
// nothing else, also when the folder is the working directory.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "dem/errors.h"
#include "io/output.h"

namespace {

namespace fs = std::filesystem;

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// What the executables write into an output folder (one of each kind).
const std::vector<std::string> kRunOutputs = {
    "shear.csv",           "timeseries.csv",      "scene.pvd",          "particles.pvd",
    "contacts.pvd",        "walls.pvd",           "checkpoint.ckpt",    "checkpoint.ckpt.tmp",
    "specimen.ckpt",       "parameters.prm",      "geometry.vtp",       "specimen.data",
    "sheared.data",        "mohr_coulomb.txt",    "fit.csv",            "fit_summary.csv",
    "report.md",           "baseline_50kPa.csv",  "best_12.5kPa.csv",   "vtk/particles_000001.vtu",
    "vtk/contacts_000001.vtp", "vtk/wall_top_plate_000002.vtp", "vtk/fe_cap_plate_000003.vtu",
    "sigma_50kPa/shear.csv", "sigma_50kPa/vtk/particles_000000.vtu",
    // a distributed run's frame: the summaries and one piece per process
    "vtk/particles_000004.pvtu", "vtk/particles_p1_000004.vtu", "vtk/contacts_000004.pvtp",
    "vtk/contacts_p0_000004.vtp"};

// A user's files beside them: tables and series of other names, a log, inputs, files in
// vtk/ and sigma_*/ that are no frames or outputs, and a folder of the user's own.
const std::vector<std::string> kUserFiles = {
    "notes.csv",  "data.csv",       "shear_old.csv",    "results.pvd",    "run.log",
    "saved.ckpt", "input.prm",      "beads.data",       "baseline_lab.csv", "mesh.vtu",
    "vtk/readme.txt", "vtk/mine.vtu", "vtk/mine.pvtu", "sigma_50kPa/notes.csv", "mine/shear.csv"};

class OutputFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gb_overwrite_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    for (const auto& f : kRunOutputs) write_text(dir_ / f, "run");
    for (const auto& f : kUserFiles) write_text(dir_ / f, "mine");
  }
  void TearDown() override {
    std::error_code ec;
    fs::current_path(cwd_, ec);
    fs::remove_all(dir_, ec);
  }
  void expect_only_run_outputs_removed() const {
    for (const auto& f : kRunOutputs) EXPECT_FALSE(fs::exists(dir_ / f)) << f << " (a run's output) was kept";
    for (const auto& f : kUserFiles) {
      ASSERT_TRUE(fs::exists(dir_ / f)) << f << " (not written by a run) was removed";
      std::ifstream in(dir_ / f);
      std::string text;
      std::getline(in, text);
      EXPECT_EQ(text, "mine") << f;
    }
  }
  fs::path dir_;
  fs::path cwd_ = fs::current_path();
};

TEST_F(OutputFolder, OverwriteRemovesOnlyTheRunsOutputs) {
  EXPECT_EQ(dem::remove_run_outputs(dir_.string()), kRunOutputs.size());
  expect_only_run_outputs_removed();
  // vtk/ and sigma_50kPa/ hold the user's files still, so they stay.
  EXPECT_TRUE(fs::is_directory(dir_ / "vtk"));
  EXPECT_TRUE(fs::is_directory(dir_ / "sigma_50kPa"));
  // A second clean-up finds nothing of a run's.
  EXPECT_EQ(dem::remove_run_outputs(dir_.string()), 0u);
}

TEST_F(OutputFolder, OverwriteInTheWorkingDirectoryKeepsTheUsersFiles) {
  // Output/folder = "." and the same folder by another spelling.
  fs::current_path(dir_);
  dem::prepare_output_folder(".", true);
  expect_only_run_outputs_removed();
  for (const auto& f : kRunOutputs) write_text(dir_ / f, "run");
  dem::prepare_output_folder("./", true);
  expect_only_run_outputs_removed();
  for (const auto& f : kRunOutputs) write_text(dir_ / f, "run");
  dem::prepare_output_folder(fs::current_path().string(), true);
  expect_only_run_outputs_removed();
}

TEST_F(OutputFolder, EmptiedVtkFolderGoesAndNonEmptyFolderIsRefusedWithoutOverwrite) {
  for (const auto& f : kUserFiles) fs::remove(dir_ / f);
  EXPECT_THROW(dem::prepare_output_folder(dir_.string(), false), dem::InputError);
  for (const auto& f : kRunOutputs) EXPECT_TRUE(fs::exists(dir_ / f)) << f;  // refused: nothing removed
  dem::prepare_output_folder(dir_.string(), true);
  EXPECT_FALSE(fs::exists(dir_ / "vtk"));
  EXPECT_FALSE(fs::exists(dir_ / "sigma_50kPa"));
  EXPECT_TRUE(fs::is_directory(dir_ / "mine"));
}

}  // namespace
