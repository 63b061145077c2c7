// Loads every dataset of a .pvd time series with VTK's XML readers and reports what it holds.
// Exits non-zero if the series is empty, a file fails to load, or a particle file is empty
// (with `particles`, if a particle file, .vtu or a distributed run's .pvtu, does not hold
// exactly that many points).
//   check_vtk_series series.pvd [min_datasets [particles]]
#include <vtkCommand.h>
#include <vtkDataSet.h>
#include <vtkPolyData.h>
#include <vtkUnstructuredGrid.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkCellData.h>
#include <vtkXMLPPolyDataReader.h>
#include <vtkXMLPUnstructuredGridReader.h>
#include <vtkXMLPolyDataReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>

namespace {
class ErrorFlag : public vtkCommand {
 public:
  static ErrorFlag* New() { return new ErrorFlag; }
  void Execute(vtkObject*, unsigned long, void*) override { failed = true; }
  bool failed = false;
};

template <typename Reader>
bool load(const std::string& path, vtkIdType& points, vtkIdType& cells, int& arrays) {
  vtkNew<Reader> reader;
  vtkNew<ErrorFlag> flag;
  reader->AddObserver(vtkCommand::ErrorEvent, flag);
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkDataSet* d = reader->GetOutput();
  if (flag->failed || !d) return false;
  points = d->GetNumberOfPoints();
  cells = d->GetNumberOfCells();
  arrays = d->GetPointData()->GetNumberOfArrays() + d->GetCellData()->GetNumberOfArrays();
  return true;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: check_vtk_series series.pvd [min_datasets]\n";
    return 2;
  }
  const std::string pvd = argv[1];
  const long min_sets = argc > 2 ? std::atol(argv[2]) : 1;
  const long particles = argc > 3 ? std::atol(argv[3]) : 0;
  std::ifstream in(pvd);
  if (!in) {
    std::cerr << pvd << ": cannot open\n";
    return 1;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::string dir = pvd.find('/') == std::string::npos ? "." : pvd.substr(0, pvd.rfind('/'));
  const std::regex ds("<DataSet[^>]*file=\"([^\"]+)\"");
  long n = 0, bad = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), ds); it != std::sregex_iterator(); ++it) {
    const std::string file = dir + "/" + (*it)[1].str();
    vtkIdType points = 0, cells = 0;
    int arrays = 0;
    bool ok;
    const auto ends = [&](const char* ext) {
      const std::string e = ext;
      return file.size() > e.size() && file.compare(file.size() - e.size(), e.size(), e) == 0;
    };
    const auto counted = [&]() { return particles > 0 ? points == particles : points > 0; };
    if (ends(".pvtu"))  // a distributed run's frame: one piece per process
      ok = load<vtkXMLPUnstructuredGridReader>(file, points, cells, arrays) && counted();
    else if (ends(".pvtp"))
      ok = load<vtkXMLPPolyDataReader>(file, points, cells, arrays);
    else if (ends(".vtu"))
      ok = load<vtkXMLUnstructuredGridReader>(file, points, cells, arrays) && counted();
    else
      ok = load<vtkXMLPolyDataReader>(file, points, cells, arrays);
    ++n;
    if (!ok) {
      ++bad;
      std::cerr << "FAILED to load " << file << " (" << points << " points"
                << (particles > 0 ? ", expected " + std::to_string(particles) : std::string()) << ")\n";
    } else if (n <= 3) {
      std::cout << file << ": " << points << " points, " << cells << " cells, " << arrays
                << " arrays\n";
    }
  }
  std::cout << pvd << ": " << n << " datasets, " << bad << " failed\n";
  return (bad == 0 && n >= min_sets) ? 0 : 1;
}
