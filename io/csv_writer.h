#pragma once
// Comma-separated table writer: a header line of column names (units in the names, e.g.
// "time_s"), then one line per row with values formatted as %.10g. Rows are buffered and
// written on flush(), at least every 100 rows, and in the destructor.
#include <cstddef>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace dem {

class CsvWriter {
 public:
  // Creates (truncates) the file and writes the header. Throws InputError naming the path if
  // the file cannot be opened, std::invalid_argument on an empty column list or a name
  // containing a comma, quote or line break.
  // With append = true the file is opened for appending and no header is written (used
  // when a run restarts from a checkpoint).
  CsvWriter(const std::string& path, std::vector<std::string> columns, bool append = false);
  ~CsvWriter();
  CsvWriter(CsvWriter&&) noexcept = default;
  CsvWriter& operator=(CsvWriter&&) noexcept;
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  // Appends a row; throws std::invalid_argument if values.size() differs from the header.
  void row(const std::vector<double>& values);
  // Writes the buffered rows to the file; throws InputError naming the path on failure.
  void flush();

  const std::string& path() const { return path_; }
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  static constexpr std::size_t kRowsPerFlush = 100;

  std::string path_;
  std::vector<std::string> columns_;
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::string buffer_;
  std::size_t rows_buffered_ = 0;
};

}  // namespace dem
