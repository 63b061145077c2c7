#include "io/csv_writer.h"

#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "dem/errors.h"
#include "io/number_format.h"

namespace dem {

namespace {

// A value as %.10g.
void append_value(std::string& out, double v) { append_number(out, v, 10); }

std::string error_text(int err) {
  return err != 0 ? std::string(": ") + std::strerror(err) : "";
}

}  // namespace

CsvWriter::CsvWriter(const std::string& path, std::vector<std::string> columns, bool append)
    : path_(path), columns_(std::move(columns)) {
  if (columns_.empty()) throw std::invalid_argument("CsvWriter: no columns for '" + path_ + "'");
  for (const std::string& c : columns_) {
    if (c.find_first_of(",\"\r\n") != std::string::npos) {
      throw std::invalid_argument("CsvWriter: column name '" + c + "' of '" + path_ +
                                  "' contains a comma, quote or line break");
    }
  }
  errno = 0;
  file_.reset(std::fopen(path_.c_str(), append ? "a" : "w"));
  if (!file_)
    throw InputError("cannot open CSV file '" + path_ + "' for writing" + error_text(errno));
  if (append) return;
  for (std::size_t k = 0; k < columns_.size(); ++k) {
    if (k != 0) buffer_ += ',';
    buffer_ += columns_[k];
  }
  buffer_ += '\n';
  flush();
}

CsvWriter& CsvWriter::operator=(CsvWriter&& other) noexcept {
  if (this != &other) {
    try {
      if (file_) flush();
    } catch (...) {
    }
    path_ = std::move(other.path_);
    columns_ = std::move(other.columns_);
    file_ = std::move(other.file_);
    buffer_ = std::move(other.buffer_);
    rows_buffered_ = other.rows_buffered_;
    other.rows_buffered_ = 0;
  }
  return *this;
}

CsvWriter::~CsvWriter() {
  try {
    if (file_) flush();
  } catch (...) {
    // Destructors must not throw; an explicit flush() reports write errors.
  }
}

void CsvWriter::row(const std::vector<double>& values) {
  if (values.size() != columns_.size()) {
    throw std::invalid_argument("CsvWriter: row of " + std::to_string(values.size()) +
                                " values for " + std::to_string(columns_.size()) + " columns in '" +
                                path_ + "'");
  }
  for (std::size_t k = 0; k < values.size(); ++k) {
    if (k != 0) buffer_ += ',';
    append_value(buffer_, values[k]);
  }
  buffer_ += '\n';
  if (++rows_buffered_ >= kRowsPerFlush) flush();
}

void CsvWriter::flush() {
  if (!file_) throw std::logic_error("CsvWriter::flush on a moved-from writer");
  errno = 0;
  const std::size_t written = std::fwrite(buffer_.data(), 1, buffer_.size(), file_.get());
  const bool ok = written == buffer_.size() && std::fflush(file_.get()) == 0;
  buffer_.clear();
  rows_buffered_ = 0;
  if (!ok) throw InputError("cannot write CSV file '" + path_ + "'" + error_text(errno));
}

}  // namespace dem
