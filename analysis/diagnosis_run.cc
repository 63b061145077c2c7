#include "analysis/diagnosis_run.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace analysis {
namespace fs = std::filesystem;

namespace {

std::string fmt(double v, int digits = 3) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the baseline parameter file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// "A/B/entry" = value as nested subsections.
std::string settings_text(const std::vector<std::pair<std::string, std::string>>& settings) {
  std::ostringstream s;
  for (const auto& [path, value] : settings) {
    std::vector<std::string> parts;
    std::size_t a = 0, b;
    while ((b = path.find('/', a)) != std::string::npos) parts.push_back(path.substr(a, b - a)), a = b + 1;
    for (const auto& p : parts) s << "subsection " << p << "\n";
    s << "  set " << path.substr(a) << " = " << value << "\n";
    for (std::size_t i = 0; i < parts.size(); ++i) s << "end\n";
  }
  return s.str();
}

std::string last_line(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

std::string value_text(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

}  // namespace

std::string fnv1a_hex(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a offset basis
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;  // FNV prime
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

ProcessRunner::ProcessRunner(std::string executable, std::string baseline_prm, std::string cache_dir, int jobs,
                             std::ostream& progress)
    : executable_(std::move(executable)),
      baseline_(fs::absolute(baseline_prm).lexically_normal().string()),
      baseline_text_(read_text(baseline_prm)),
      cache_(fs::absolute(cache_dir).lexically_normal().string()),
      jobs_(std::max(1, jobs)),
      log_(progress) {
  if (access(executable_.c_str(), X_OK) != 0) throw InputError(executable_ + ": the scenario executable is missing or not executable");
  fs::create_directories(cache_);
}

std::string ProcessRunner::cache_key(const std::string& text) const {
  // The key leaves out where the baseline and the cache lie, so a moved checkout or cache
  // folder keeps its finished runs.
  std::string t = text;
  for (const auto& [from, to] : {std::pair<std::string, std::string>{cache_, "@cache"}, {baseline_, "@baseline"}})
    for (std::size_t p = 0; (p = t.find(from, p)) != std::string::npos; p += to.size()) t.replace(p, from.size(), to);
  return fnv1a_hex(baseline_text_ + t);
}

std::string ProcessRunner::parameter_text(const RunSpec& r, const std::string& specimen) const {
  std::ostringstream s;
  s << "# one simulation of a diagnosis (generated; the cache key is a hash of this text and the baseline's)\n"
    << "include " << baseline_ << "\n"
    << "subsection Particles\n  set seed = " << r.seed << "\nend\n"
    << "subsection Preparation\n  set normal stress = " << value_text(r.normal_stress_kPa * 1e3) << "\nend\n"
    << "subsection Shear\n  set frame interval = 1\nend\n"
    << settings_text(r.settings);
  if (!specimen.empty()) s << "subsection Checkpoint\n  set specimen = " << specimen << "\nend\n";
  return s.str();
}

std::vector<bool> ProcessRunner::execute(const std::vector<Job>& jobs) {
  std::vector<bool> ok(jobs.size(), false), finished(jobs.size(), false);
  std::vector<std::size_t> todo;
  std::map<std::string, std::size_t> first;  // identical jobs run once
  std::vector<std::size_t> same(jobs.size());
  std::size_t cached = 0;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    same[k] = first.emplace(jobs[k].hash, k).first->second;
    if (fs::exists(cache_ + "/" + jobs[k].hash + ".done")) {
      ok[k] = finished[k] = true;
      ++cached;
    } else if (same[k] == k) {
      todo.push_back(k);
    }
  }
  cached_ += cached;
  const auto t0 = std::chrono::steady_clock::now();
  std::map<pid_t, std::size_t> running;
  std::size_t done = 0, failed = 0;
  const std::string base_dir = fs::path(baseline_).parent_path().string();
  auto launch = [&](std::size_t k) {
    const Job& j = jobs[k];
    const std::string folder = cache_ + "/" + j.hash, prm = folder + ".prm", logf = folder + ".log";
    {
      std::ofstream out(prm + ".tmp");
      out << j.text << "subsection Output\n  set folder = " << folder
          << "\n  set overwrite = true\n  set progress interval = 3600\nend\n";
    }
    fs::rename(prm + ".tmp", prm);
    const pid_t pid = fork();
    if (pid == 0) {
      const int fd = open(logf.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) dup2(fd, 1), dup2(fd, 2);
      if (chdir(base_dir.c_str()) != 0) _exit(126);
      execl(executable_.c_str(), executable_.c_str(), prm.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    if (pid < 0) throw InputError("cannot start " + executable_);
    running[pid] = k;
    ++started_;
  };
  auto progress = [&]() {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log_ << "diagnose: simulations " << done << "/" << todo.size() << " run" << (cached ? ", " : "")
         << (cached ? std::to_string(cached) + " cached" : "") << (failed ? ", " + std::to_string(failed) + " failed" : "")
         << ", " << static_cast<int>(t) << " s" << std::endl;
  };
  std::vector<bool> started(jobs.size(), false);
  for (;;) {
    // Start what may start: a job whose prerequisite failed fails without running.
    for (const std::size_t k : todo) {
      if (started[k] || running.size() >= static_cast<std::size_t>(jobs_)) continue;
      const std::size_t dep = jobs[k].after == SIZE_MAX ? SIZE_MAX : same[jobs[k].after];
      if (dep != SIZE_MAX && !finished[dep]) continue;
      started[k] = true;
      if (dep != SIZE_MAX && !ok[dep]) {
        finished[k] = true;
        ++done, ++failed;
        log_ << "diagnose: a run was skipped: the specimen it shears failed (" << cache_ << "/" << jobs[dep].hash
             << ".log)" << std::endl;
        progress();
        continue;
      }
      launch(k);
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) break;
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const std::size_t k = it->second;
    running.erase(it);
    const std::string folder = cache_ + "/" + jobs[k].hash;
    // A specimen run is stopped right after preparation: its shear record is too short for the
    // scenario's own curve analysis, so only its checkpoint counts.
    const bool success = jobs[k].product == "specimen.ckpt"
                             ? fs::exists(folder + "/specimen.ckpt")
                             : WIFEXITED(status) && WEXITSTATUS(status) == 0 && fs::exists(folder + "/shear.csv");
    ++done;
    finished[k] = true;
    if (success) {
      std::ofstream(folder + ".done") << "ok\n";
      ok[k] = true;
    } else {
      ++failed;
      log_ << "diagnose: a run failed (" << folder << ".log: " << last_line(folder + ".log") << ")" << std::endl;
    }
    progress();
  }
  for (std::size_t k = 0; k < jobs.size(); ++k) ok[k] = ok[same[k]];
  return ok;
}

std::vector<std::optional<ShearCurve>> ProcessRunner::run(const std::vector<RunSpec>& runs) {
  // One job list: the shared specimens (the baseline prepared per seed and normal stress and
  // stopped at once) first, then the runs that prepare their own specimen (the longest, and
  // free to start at once), then the runs that shear a shared specimen once it exists.
  std::vector<Job> jobs;
  std::map<std::string, std::size_t> prep_of;
  std::vector<std::size_t> job_of(runs.size(), SIZE_MAX), specimen_job(runs.size(), SIZE_MAX);
  for (std::size_t k = 0; k < runs.size(); ++k) {
    if (runs[k].own_preparation) continue;
    RunSpec p;
    p.seed = runs[k].seed;
    p.normal_stress_kPa = runs[k].normal_stress_kPa;
    p.settings = {{"Shear/displacement", "1e-5"}, {"Shear/record interval", "5e-6"}};
    const std::string text = parameter_text(p, "");
    const std::string hash = cache_key(text);
    const auto [it, fresh] = prep_of.emplace(hash, jobs.size());
    if (fresh) jobs.push_back({hash, text, "specimen.ckpt"});
    specimen_job[k] = it->second;
  }
  for (const bool own : {true, false})
    for (std::size_t k = 0; k < runs.size(); ++k) {
      if (runs[k].own_preparation != own) continue;
      const std::size_t dep = specimen_job[k];
      const std::string text =
          parameter_text(runs[k], dep == SIZE_MAX ? "" : cache_ + "/" + jobs[dep].hash + "/specimen.ckpt");
      job_of[k] = jobs.size();
      jobs.push_back({cache_key(text), text, "shear.csv", dep});
    }
  const auto ok = execute(jobs);
  std::vector<std::optional<ShearCurve>> out(runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    if (!ok[job_of[k]]) continue;
    try {
      out[k] = read_shear_curve_csv(cache_ + "/" + jobs[job_of[k]].hash + "/shear.csv");
    } catch (const InputError& e) {
      log_ << "diagnose: " << e.what() << std::endl;
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

FeatureMap features_of(const std::vector<std::pair<double, ShearCurve>>& curves, const FeatureSettings& fs) {
  std::vector<std::pair<double, std::vector<double>>> v;
  for (const auto& [s, c] : curves) v.emplace_back(s, curve_feature_values(c, fs));
  return feature_map(v);
}

namespace {

RunSpec effect_run(const Effect* e, double m, double stress, std::uint64_t seed) {
  RunSpec r;
  r.seed = seed;
  r.normal_stress_kPa = stress;
  if (e) {
    r.settings = e->settings;
    r.settings.emplace_back(e->parameter, value_text(m));
    r.own_preparation = e->preparation;
  }
  return r;
}

// Curves per stress of the runs [first, first + n), or nothing if one failed.
std::optional<std::vector<std::pair<double, ShearCurve>>> gather(const std::vector<std::optional<ShearCurve>>& c,
                                                                  std::size_t first,
                                                                  const std::vector<double>& stresses) {
  std::vector<std::pair<double, ShearCurve>> out;
  for (std::size_t s = 0; s < stresses.size(); ++s) {
    if (!c[first + s]) return std::nullopt;
    out.emplace_back(stresses[s], *c[first + s]);
  }
  return out;
}

const Effect* find_effect(const std::vector<Effect>& effects, const std::string& name) {
  for (const auto& e : effects)
    if (e.name == name) return &e;
  return nullptr;
}

}  // namespace

DiagnosisOutcome run_diagnosis(const DiagnosisSetup& setup, SimulationRunner& runner, std::ostream& log) {
  const auto& st = setup.normal_stresses_kPa;
  if (st.empty()) throw InputError("a diagnosis needs at least one normal stress");
  if (setup.grid_points < 2) throw InputError("a diagnosis needs at least 2 grid points per effect");
  std::vector<RunSpec> specs;
  for (double s : st) specs.push_back(effect_run(nullptr, 0, s, setup.seed));
  for (const Effect& e : setup.effects)
    for (int j = 0; j < setup.grid_points; ++j)
      for (double s : st)
        specs.push_back(effect_run(&e, e.from_unit(double(j) / (setup.grid_points - 1)), s, setup.seed));
  log << "diagnose: " << specs.size() << " simulations (baseline and " << setup.effects.size() << " effects x "
      << setup.grid_points << " magnitudes x " << st.size() << " normal stress" << (st.size() > 1 ? "es" : "") << ")"
      << std::endl;
  const auto curves = runner.run(specs);
  DiagnosisOutcome out;
  const auto base = gather(curves, 0, st);
  if (!base) throw InputError("the baseline simulation failed; see the log of its run in the cache folder");
  out.baseline_curves = *base;
  const FeatureMap baseline = features_of(*base, setup.features);
  std::vector<Calibration> cals;
  std::size_t at = st.size();
  out.scans.reserve(setup.effects.size());
  for (const Effect& e : setup.effects) {
    EffectScan scan;
    scan.effect = &e;
    for (int j = 0; j < setup.grid_points; ++j, at += st.size()) {
      scan.magnitudes.push_back(e.from_unit(double(j) / (setup.grid_points - 1)));
      const auto c = gather(curves, at, st);
      FeatureMap f;
      if (c) {
        try {
          f = features_of(*c, setup.features);
        } catch (const InputError& err) {
          log << "diagnose: " << e.name << " at " << e.format(scan.magnitudes.back()) << ": " << err.what() << std::endl;
        }
      }
      scan.features.push_back(f);
    }
    if (e.baseline_value) {
      scan.magnitudes.push_back(*e.baseline_value);
      scan.features.push_back(baseline);
    }
    out.scans.push_back(scan);
  }
  const GapReport before = gaps(setup.targets, baseline);
  for (const auto& scan : out.scans)
    if (auto c = calibrate(scan, setup.targets, before)) cals.push_back(*c);
    else log << "diagnose: " << scan.effect->name << ": fewer than two successful runs, not calibrated" << std::endl;
  out.diagnosis = rank_effects(setup.targets, baseline, cals, out.scans);
  const Calibration* top = out.diagnosis.ranking.empty() ? nullptr : &out.diagnosis.ranking.front();
  if (top) out.predicted_shrink = before.overall - top->after.overall;
  if (setup.realise && out.diagnosis.best != "none") {
    const Effect* e = find_effect(setup.effects, out.diagnosis.best);
    std::vector<RunSpec> r;
    for (double s : st) r.push_back(effect_run(e, top->magnitude, s, setup.seed));
    const auto c = gather(runner.run(r), 0, st);
    if (c) {
      out.best_curves = *c;
      out.realised = gaps(setup.targets, features_of(*c, setup.features));
      out.realised_shrink = before.overall - out.realised->overall;
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

std::vector<BlindCase> draw_blind_cases(const std::vector<Effect>& effects, const BlindSettings& s) {
  std::mt19937_64 rng(s.rng_seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t n = s.cases ? s.cases : effects.size() + 1;
  std::vector<BlindCase> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = i % (effects.size() + 1);
    const double draw = u(rng);
    if (k < effects.size()) {
      out[i].hidden = effects[k].name;
      out[i].magnitude = effects[k].from_unit(draw);
    } else {
      out[i].hidden = "none";
    }
  }
  return out;
}

BlindScores run_blind(std::vector<BlindCase>& cases, const DiagnosisSetup& base, const BlindSettings& s,
                      SimulationRunner& runner, const std::string& folder, std::ostream& log) {
  fs::create_directories(folder);
  // 1. Synthetic lab: every case's replicates in one batch.
  std::vector<RunSpec> lab;
  for (const auto& c : cases) {
    const Effect* e = c.hidden == "none" ? nullptr : find_effect(base.effects, c.hidden);
    for (std::size_t r = 0; r < s.replicates; ++r)
      lab.push_back(effect_run(e, c.magnitude, s.normal_stress_kPa, s.first_replicate_seed + r));
  }
  log << "blind: " << cases.size() << " cases x " << s.replicates << " replicates of synthetic lab data" << std::endl;
  const auto lab_curves = runner.run(lab);
  // 2. Noise, files, and the diagnosis from the files alone.
  std::vector<DiagnosisOutcome> outcomes(cases.size());
  std::vector<bool> diagnosed(cases.size(), false);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/case_%02zu", i + 1);
    const std::string dir = folder + name;
    fs::create_directories(dir);
    std::mt19937_64 rng(s.rng_seed + 1000 + i);
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<std::string> files;
    for (std::size_t r = 0; r < s.replicates; ++r) {
      const auto& c = lab_curves[i * s.replicates + r];
      if (!c) continue;
      const std::string f = dir + "/lab_" + std::to_string(r + 1) + ".csv";
      std::ofstream out(f);
      out << "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm,normal_stress_kPa\n";
      for (std::size_t k = 0; k < c->displacement_mm.size(); ++k) {
        const double tau = c->shear_stress_kPa[k] + s.noise.stress_kPa * g(rng);
        const double v = c->vertical_mm[k] + s.noise.vertical_mm * g(rng);
        out << value_text(c->displacement_mm[k]) << "," << value_text(tau) << "," << value_text(v) << ","
            << value_text(s.normal_stress_kPa) << "\n";
      }
      files.push_back(f);
    }
    if (files.size() < 2) {
      cases[i].verdict = "synthetic lab runs failed";
      log << "blind: case " << i + 1 << ": fewer than two synthetic replicates ran; skipped" << std::endl;
      continue;
    }
    DiagnosisSetup d = base;
    d.targets = targets_from_curves(read_lab_groups(files, {s.normal_stress_kPa}), d.features, s.noise);
    d.normal_stresses_kPa = {s.normal_stress_kPa};
    d.realise = false;
    outcomes[i] = run_diagnosis(d, runner, log);
    diagnosed[i] = true;
    const Diagnosis& dg = outcomes[i].diagnosis;
    cases[i].diagnosed = dg.best;
    cases[i].verdict = dg.verdict;
    cases[i].gap_before = dg.before.overall;
    if (dg.best != "none") {
      const Calibration& top = dg.ranking.front();
      cases[i].diagnosed_magnitude = top.magnitude;
      cases[i].low = top.low;
      cases[i].high = top.high;
      cases[i].predicted_shrink = outcomes[i].predicted_shrink;
    }
    log << "blind: case " << i + 1 << "/" << cases.size() << ": hidden " << cases[i].hidden << ", diagnosed "
        << cases[i].diagnosed << std::endl;
  }
  // 3. Realised shrink: the baseline with the diagnosed effect at its calibrated magnitude.
  std::vector<RunSpec> real;
  std::vector<std::size_t> real_case;
  for (std::size_t i = 0; i < cases.size(); ++i)
    if (diagnosed[i] && cases[i].diagnosed != "none") {
      real.push_back(effect_run(find_effect(base.effects, cases[i].diagnosed), cases[i].diagnosed_magnitude,
                                s.normal_stress_kPa, base.seed));
      real_case.push_back(i);
    }
  const auto real_curves = runner.run(real);
  for (std::size_t k = 0; k < real.size(); ++k) {
    if (!real_curves[k]) continue;
    const std::size_t i = real_case[k];
    const auto g = gaps(outcomes[i].diagnosis.targets,
                        features_of({{s.normal_stress_kPa, *real_curves[k]}}, base.features));
    cases[i].realised_shrink = outcomes[i].diagnosis.before.overall - g.overall;
    cases[i].realised = true;
  }
  // 4. Scores.
  BlindScores sc;
  std::vector<double> merr;
  for (auto& c : cases) {
    if (c.diagnosed.empty()) continue;
    if (c.hidden == "none") {
      ++sc.none_cases;
      if (c.diagnosed != "none") ++sc.false_attributions;
    } else {
      ++sc.effect_cases;
      if (c.diagnosed == c.hidden) {
        ++sc.correct;
        const Effect* e = find_effect(base.effects, c.hidden);
        c.magnitude_error = std::abs(e->to_unit(c.diagnosed_magnitude) - e->to_unit(c.magnitude));
        merr.push_back(c.magnitude_error);
      }
    }
    if (c.realised) {
      ++sc.shrink_checked;
      if (std::abs(c.realised_shrink - c.predicted_shrink) <= 0.2 * std::abs(c.predicted_shrink)) ++sc.shrink_within;
    }
  }
  if (!merr.empty()) {
    std::sort(merr.begin(), merr.end());
    sc.median_magnitude_error = merr[merr.size() / 2];
  }
  std::ofstream csv(folder + "/blind_cases.csv");
  csv << "case,hidden,hidden_magnitude,diagnosed,diagnosed_magnitude,interval_low,interval_high,gap_before_sd,"
         "predicted_shrink_sd,realised_shrink_sd,magnitude_error_prior_scale\n";
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    csv << i + 1 << "," << c.hidden << "," << value_text(c.magnitude) << "," << c.diagnosed << ","
        << value_text(c.diagnosed_magnitude) << "," << value_text(c.low) << "," << value_text(c.high) << ","
        << value_text(c.gap_before) << "," << value_text(c.predicted_shrink) << ","
        << (c.realised ? value_text(c.realised_shrink) : "") << "," << value_text(c.magnitude_error) << "\n";
  }
  return sc;
}

std::string blind_table_markdown(const std::vector<BlindCase>& cases, const BlindScores& s) {
  std::ostringstream o;
  o << "| case | hidden effect | hidden magnitude | diagnosed | calibrated (interval) | gap before (sd) | "
       "predicted shrink (sd) | realised shrink (sd) |\n|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    o << "| " << i + 1 << " | " << c.hidden << " | " << (c.hidden == "none" ? "-" : fmt(c.magnitude)) << " | "
      << (c.diagnosed.empty() ? "(not run)" : c.diagnosed) << " | "
      << (c.diagnosed.empty() || c.diagnosed == "none" ? "-"
                                                      : fmt(c.diagnosed_magnitude) + " (" + fmt(c.low) + " - " +
                                                            fmt(c.high) + ")")
      << " | " << fmt(c.gap_before) << " | " << (c.diagnosed == "none" ? "-" : fmt(c.predicted_shrink)) << " | "
      << (c.realised ? fmt(c.realised_shrink) : "-") << " |\n";
  }
  o << "\ntop-1 identification: " << s.correct << " / " << s.effect_cases << " = " << fmt(100 * s.top1(), 3)
    << " % (target >= 80 %)\n"
    << "false attribution on no-effect cases: " << s.false_attributions << " / " << s.none_cases << " = "
    << fmt(100 * s.false_rate(), 3) << " % (target <= 10 %)\n"
    << "median magnitude error of correct identifications: " << fmt(s.median_magnitude_error, 2)
    << " of the prior range (on its scale)\n"
    << "realised shrink within +-20 % of predicted: " << s.shrink_within << " / " << s.shrink_checked << " = "
    << fmt(100 * s.shrink_rate(), 3) << " %\n";
  return o.str();
}

}  // namespace analysis
