#pragma once
// The reports of the diagnose executable: the Markdown report, gap table, curve CSVs and
// plot manifest of a grid diagnosis, the Markdown report of an ensemble diagnosis.
#include <optional>
#include <string>
#include <vector>

#include "analysis/diagnosis.h"
#include "analysis/diagnosis_run.h"
#include "analysis/lab_data.h"

namespace diagnose {

// v with `digits` significant digits (io/number_format.h), "-" when it is not finite.
std::string number_or_dash(double v, int digits = 3);

// The report of a grid diagnosis in `folder` (report.md, gaps.csv, the baseline and best
// curves, plot_manifest.csv) with the inputs it had.
void report(const std::string& folder, const analysis::DiagnosisOutcome& o, const std::vector<analysis::LabGroup>& groups,
            const std::vector<analysis::DirectionalFinding>& findings, const analysis::MeasurementNoise& noise,
            const analysis::FeatureSettings& fs_, const std::string& baseline, const std::vector<analysis::Effect>& effects);

// Plots of a grid report (curves.png, gaps.png) with scripts/plot_diagnosis.py; a warning
// on stderr when they cannot be made.
void plot(const std::string& folder);

// report.md of an ensemble diagnosis.
void ensemble_report(const std::string& folder, const analysis::EnsembleLibrary& lib, const analysis::EnsembleDiagnosis& d,
                     const std::vector<analysis::Target>& targets, const std::string& baseline,
                     const std::optional<analysis::ShrinkEstimate>& shrink,
                     const std::vector<analysis::EnsembleSettings::Discrepancy>& discrepancy = {});

}  // namespace diagnose
