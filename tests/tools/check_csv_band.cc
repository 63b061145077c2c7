// Regression check on a CSV column: a statistic of the column must lie in [lo, hi].
//   check_csv_band FILE COLUMN first|last|min|max|mean LO HI
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: check_csv_band FILE COLUMN first|last|min|max|mean LO HI\n";
    return 2;
  }
  const std::string file = argv[1], column = argv[2], stat = argv[3];
  const double lo = std::atof(argv[4]), hi = std::atof(argv[5]);
  std::ifstream in(file);
  if (!in) {
    std::cerr << file << ": cannot open\n";
    return 1;
  }
  std::string line, cell;
  std::getline(in, line);
  std::stringstream header(line);
  int col = -1;
  for (int k = 0; std::getline(header, cell, ','); ++k)
    if (cell == column) col = k;
  if (col < 0) {
    std::cerr << file << ": no column '" << column << "'\n";
    return 1;
  }
  std::vector<double> v;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    for (int k = 0; std::getline(row, cell, ','); ++k)
      if (k == col) v.push_back(std::stod(cell));
  }
  if (v.empty()) {
    std::cerr << file << ": no rows\n";
    return 1;
  }
  double x = v.front();
  if (stat == "last") x = v.back();
  else if (stat == "min") for (double a : v) x = std::min(x, a);
  else if (stat == "max") for (double a : v) x = std::max(x, a);
  else if (stat == "mean") { x = 0; for (double a : v) x += a; x /= v.size(); }
  else if (stat != "first") { std::cerr << "unknown statistic '" << stat << "'\n"; return 2; }
  const bool ok = std::isfinite(x) && x >= lo && x <= hi;
  std::cout << file << ": " << stat << "(" << column << ") = " << x << (ok ? " inside " : " OUTSIDE ")
            << "[" << lo << ", " << hi << "] (" << v.size() << " rows)\n";
  return ok ? 0 : 1;
}
