#pragma once
// VTK XML files of particles, contact forces and triangle meshes, written with VTK's own XML
// writers (binary "appended raw" encoding, UInt64 headers, 64-bit ids, little endian), and a
// ParaView .pvd time series. Every file is
// written to `path + ".tmp"` and then renamed onto `path`, so readers never see a partial file.
// Throw InputError naming the path when a file cannot be written.
#include <string>
#include <vector>

#include "dem/contact_record.h"
#include "dem/particles.h"
#include "dem/triangle_mesh.h"
#include "dem/vec3.h"

namespace dem {

// Unstructured grid with one VTK_VERTEX cell per owned particle (points = centres, m).
// PointData: "id" (Int64), "radius" (m), "velocity" (m/s), "angular_velocity" (rad/s),
// "force" (N), "material" (Int32).
void write_particles_vtu(const std::string& path, const ParticleData& p);

// PolyData with one line (2 points) per record. CellData: "normal_force",
// "tangential_force", "normal_force_magnitude", "tangential_force_magnitude" (N).
void write_contacts_vtp(const std::string& path, const std::vector<ContactForceRecord>& c);

// PolyData with one polygon per triangle. CellData: "force" (N) and "pressure"
// (force . normal / area, Pa, normal = mesh.normal(t)). force_per_triangle is either empty
// (zeros are written) or holds one entry per triangle (else std::invalid_argument).
void write_mesh_vtp(const std::string& path, const TriangleMesh& mesh,
                    const std::vector<Vec3>& force_per_triangle);

// Summary files of a dataset written as one piece per process: `path` (.pvtu or .pvtp) lists
// `pieces` (file names relative to its folder) with the arrays the writers above give
// particles (write_particles_pvtu) and contact forces (write_contacts_pvtp). ParaView and
// VTK's vtkXMLPUnstructuredGridReader / vtkXMLPPolyDataReader read them as one dataset.
void write_particles_pvtu(const std::string& path, const std::vector<std::string>& pieces);
void write_contacts_pvtp(const std::string& path, const std::vector<std::string>& pieces);

// ParaView collection file. Each add() rewrites the whole .pvd atomically, so a killed run
// leaves a valid file listing every dataset added so far.
class PvdSeries {
 public:
  explicit PvdSeries(std::string pvd_path);

  // Appends a dataset (file name relative to the .pvd's folder) at `time` (s) and rewrites
  // the .pvd. On failure the dataset is not kept and InputError is thrown.
  void add(double time, const std::string& file_relative_to_pvd, int part = 0);

 private:
  struct Entry {
    double time;
    std::string file;
    int part;
  };
  std::string path_;
  std::vector<Entry> entries_;

  void write() const;
};

}  // namespace dem
