#pragma once
// A result store: the shear records of finished diagnosis simulations in one gzip file, keyed
// by their cache key (ProcessRunner::cache_key), each with the parameters that made it. An ensemble library is a property of the model
// and its effect library, not of the lab data, so its simulations can be run once and shipped:
// a diagnosis that finds its runs in the store does not simulate them (docs/diagnosis.md,
// "Result store"). Only the columns a diagnosis reads are kept, as the text shear.csv held, so
// that a stored run gives the features of the run itself bit for bit.
#include <cstddef>
#include <map>
#include <string>
#include <vector>

namespace analysis {

// The shear.csv columns a diagnosis reads from a simulation (those present are kept).
const std::vector<std::string>& stored_columns();

class ResultStore {
 public:
  // An empty store; read() adds a file's runs.
  ResultStore() = default;
  // Adds the runs of a store file (gzip or plain text). Throws InputError naming the file and
  // the line if it cannot be read or is not a store.
  void read(const std::string& path);
  // Writes the store atomically (a temporary file renamed over `path`), merged with the runs
  // already in `path`: a run is never dropped. `note` goes into the header.
  void write(const std::string& path, const std::string& note) const;
  // One stored run: what it was (the baseline's file name and the run's parameter text, with
  // the cache and baseline paths written @cache and @baseline, as keyed) and its record.
  struct Run {
    std::string baseline;    // file name of the baseline .prm
    std::string parameters;  // the run's parameter text
    std::string csv;         // header and rows of the stored columns
  };
  bool has(const std::string& key) const { return runs_.count(key) != 0; }
  // The stored shear.csv text of a run (header and rows of the stored columns).
  const std::string& text(const std::string& key) const { return runs_.at(key).csv; }
  const Run& run(const std::string& key) const { return runs_.at(key); }
  // Adds a run from its shear.csv file (the stored columns only); false if it was there.
  // Throws InputError naming the file if it has no header or lacks the displacement column.
  bool add_file(const std::string& key, const std::string& shear_csv, const std::string& baseline = "",
                const std::string& parameters = "");
  std::size_t size() const { return runs_.size(); }

 private:
  std::map<std::string, Run> runs_;
};

// The stored columns of a shear.csv text, in their order there; throws InputError (naming
// `where`) if there is no header or no shear_displacement_mm column.
std::string keep_stored_columns(const std::string& csv, const std::string& where);

}  // namespace analysis
