#pragma once
// The diagnose executable's inputs and modes: the .prm reference, the resolved inputs, the
// grid and ensemble diagnosis of lab data and their blind checks. The methods live in
// analysis/diagnosis*.h; this reads their settings, runs them and writes the reports.
#include <deal.II/base/parameter_handler.h>

#include <string>

#include "analysis/diagnosis.h"
#include "analysis/diagnosis_run.h"

namespace diagnose {

void declare_parameters(dealii::ParameterHandler& prm);

// What every mode needs, read from a parameter file (relative paths resolved against its
// folder, the output folder against the working directory).
struct Inputs {
  std::string where;     // the parameter file, for messages
  std::string dir;       // its folder
  std::string baseline;  // Diagnosis/baseline
  std::string exe;       // the direct_shear executable
  std::string cache;     // cache folder of simulation runs
  std::string store;     // Diagnosis/result store (empty: none)
  bool record = false;   // Diagnosis/record results
  std::string out;       // Output/folder
  bool overwrite = false;
  int jobs = 1;
  int ranks = 1;          // Diagnosis/ranks per simulation
  bool ensemble = false;  // Diagnosis/method = ensemble
  std::string reference;  // Ensemble/reference baseline (empty: none)
  std::size_t reference_seeds = 8;
  std::size_t reference_effect_seeds = 0;  // Ensemble/reference effect seeds (0: the offset alone)
  std::string reference_store;             // Ensemble/reference result store (empty: the result store)
  analysis::DiagnosisSetup setup;
  analysis::EnsembleSettings es;
  analysis::MeasurementNoise noise;
};

// Reads the sections Diagnosis, Ensemble, Features, Noise and Output of a read parameter
// file; throws InputError naming the file and the entry on bad input.
Inputs read_inputs(dealii::ParameterHandler& prm, const std::string& file);

// Pass marks of a blind check (--require-top1, --require-false-rate); a negative top-1
// mark is none.
struct BlindLimits {
  double top1 = -1;
  double false_rate = 2;
};

// The diagnosis of the lab data of section Lab; the status of the run.
int run_lab(dealii::ParameterHandler& prm, Inputs& in);
// The blind check of section Blind; 1 when a case did not run or a pass mark is missed.
int run_blind(dealii::ParameterHandler& prm, Inputs& in, const BlindLimits& limits);

// One preparation path (issue 13, item 2): the baseline at seed Diagnosis/seed and
// Blind/normal stress, and every preparation-stage effect of Diagnosis/effects at the baseline
// value its library block declares; 1 unless each run's shear.csv equals the baseline's byte
// for byte.
int check_preparation(dealii::ParameterHandler& prm, Inputs& in);

}  // namespace diagnose
