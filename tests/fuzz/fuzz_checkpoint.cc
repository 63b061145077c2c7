// libFuzzer target: the checkpoint loader. The first byte picks what the rest is fed to:
// even: the engine's state reader (Simulation::load_state, the payload a checkpoint archive
// carries) of a small set-up with a plane, a cylinder and a triangle-mesh wall; odd: the
// archive reader (io/checkpoint.cc: magic, version, identity, CRC-32), then load_state on
// its payload. Any input must load or give a one-line InputError.
//   GB_FUZZ_WRITE_SEEDS=DIR fuzz_checkpoint -runs=0   writes a valid state and archive to DIR.
// A std::bad_alloc from load_state (a corrupted element count asking for gigabytes; run with
// ASAN_OPTIONS=allocator_may_return_null=1:max_allocation_size_mb=2048, as run_fuzz.sh does)
// is a finding of the engine's state reader: counted and printed at exit, not a crash, so
// that the campaign goes on to other paths (docs/validation.md).
#include <cstdio>
#include <cstdlib>
#include <new>
#include <fstream>
#include <memory>
#include <sstream>

#include "dem/errors.h"
#include "dem/simulation.h"
#include "dem/triangle_mesh.h"
#include "dem/walls.h"
#include "io/checkpoint.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

std::unique_ptr<dem::Simulation> make_setup() {
  dem::ParticleData p;
  const double r = 1e-3;
  for (int i = 0; i < 6; ++i)
    p.add(i + 1, {(i % 3) * 2.1 * r, (i / 3) * 2.1 * r, 1.5 * r + 0.2 * r * i}, r, 7800.0, 0);
  dem::MaterialTable m;
  m.add(dem::Material{"steel", 2e11, 0.3, 7800, 0.6, 0.3, 0.0});
  dem::SimulationSettings s;
  s.dt = 1e-7;
  auto sim = std::make_unique<dem::Simulation>(std::move(p), std::move(m), s);
  sim->add_wall(std::make_unique<dem::PlaneWall>("floor", 0, dem::Vec3{0, 0, 0}, dem::Vec3{0, 0, 1}));
  sim->add_wall(std::make_unique<dem::CylinderWall>("ring", 0, 0.0, 0.0, 0.02));
  const std::vector<std::array<dem::Vec3, 3>> soup = {
      {{{-0.01, -0.01, 0.004}, {0.01, -0.01, 0.004}, {0.01, 0.01, 0.004}}},
      {{{-0.01, -0.01, 0.004}, {0.01, 0.01, 0.004}, {-0.01, 0.01, 0.004}}}};
  sim->add_wall(std::make_unique<dem::MeshWall>("cap", 0, dem::TriangleMesh::from_soup(soup, 1e-12)));
  return sim;
}

const dem::CheckpointIdentity kIdentity{0x1234, 6};

long g_bad_alloc_raw = 0, g_bad_alloc_archive = 0;
void report_findings() {
  std::fprintf(stderr, "fuzz_checkpoint: std::bad_alloc findings: %ld from raw states, %ld from archives\n",
               g_bad_alloc_raw, g_bad_alloc_archive);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(report_findings);
  if (const char* dir = std::getenv("GB_FUZZ_WRITE_SEEDS")) {
    auto sim = make_setup();
    sim->run(200);
    std::ostringstream state;
    sim->save_state(state);
    std::ofstream(std::string(dir) + "/state.bin", std::ios::binary) << '\0' << state.str();
    const std::string archive = std::string(dir) + "/archive.tmp";
    dem::write_checkpoint(archive, kIdentity, state.str());
    std::ifstream in(archive, std::ios::binary);
    std::ofstream(std::string(dir) + "/archive.bin", std::ios::binary) << '\1' << in.rdbuf();
    std::remove(archive.c_str());
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  auto sim = make_setup();
  try {
    std::string payload(reinterpret_cast<const char*>(data) + 1, size - 1);
    if (data[0] & 1u) {
      const std::string path = gb_fuzz::write_input("ckpt", ".ckpt", data + 1, size - 1);
      payload = dem::read_checkpoint(path, kIdentity, true);
    }
    std::istringstream in(payload);
    sim->load_state(in);
    sim->run(5);  // a loaded state must also step
  } catch (const dem::InputError& e) {
    gb_fuzz::check_one_line(e.what());
  } catch (const dem::SimulationError& e) {
    gb_fuzz::check_one_line(e.what());
  } catch (const std::bad_alloc&) {
    ++((data[0] & 1u) ? g_bad_alloc_archive : g_bad_alloc_raw);
  }
  return 0;
}
