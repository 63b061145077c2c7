#include "analysis/diagnosis_run.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include "analysis/csv_fields.h"
#include "io/number_format.h"

namespace analysis {
namespace fs = std::filesystem;

namespace {
// The names of v separated by sep.
std::string joined(const std::vector<std::string>& v, const char* sep = " ") {
  std::string out;
  for (const auto& n : v) out += (out.empty() ? "" : sep) + n;
  return out;
}

std::string fmt(double v, int digits = 3) { return dem::format_number(v, digits); }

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

std::string value_text(double v) { return dem::format_number(v, 9); }

}  // namespace

std::string fnv1a_hex(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a offset basis
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;  // FNV prime
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

namespace {
// The first executable file `name` on PATH, or "" if there is none.
std::string on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const std::string f = (dir.empty() ? std::string(".") : dir) + "/" + name;
    if (access(f.c_str(), X_OK) == 0) return f;
  }
  return "";
}
}  // namespace

ProcessRunner::ProcessRunner(std::string executable, std::string baseline_prm, std::string cache_dir, int jobs,
                             std::ostream& progress, int ranks)
    : executable_(std::move(executable)),
      baseline_(fs::absolute(baseline_prm).lexically_normal().string()),
      baseline_text_(read_text(baseline_prm)),
      cache_(fs::absolute(cache_dir).lexically_normal().string()),
      jobs_(std::max(1, jobs)),
      ranks_(std::max(1, ranks)),
      log_(progress) {
  if (access(executable_.c_str(), X_OK) != 0) throw InputError(executable_ + ": the scenario executable is missing or not executable");
  if (ranks_ > 1 && on_path("mpirun").empty())
    throw InputError("Diagnosis/ranks per simulation = " + std::to_string(ranks_) +
                     ": no mpirun on PATH (install openmpi-bin, or set 1 to run each simulation serially)");
  fs::create_directories(cache_);
}

std::string ProcessRunner::portable_text(const std::string& text) const {
  std::string t = text;
  for (const auto& [from, to] : {std::pair<std::string, std::string>{cache_, "@cache"}, {baseline_, "@baseline"}})
    for (std::size_t p = 0; (p = t.find(from, p)) != std::string::npos; p += to.size()) t.replace(p, from.size(), to);
  return t;
}

std::string ProcessRunner::keyed_text(const std::string& text) const {
  // The key leaves out where the baseline and the cache lie, so a moved checkout or cache
  // folder keeps its finished runs.
  std::string t = portable_text(text);
  if (ranks_ > 1) t += "# ranks " + std::to_string(ranks_) + "\n";
  return t;
}

std::string ProcessRunner::cache_key(const std::string& text) const { return fnv1a_hex(baseline_text_ + keyed_text(text)); }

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
  std::size_t cached = 0, stored = 0;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    same[k] = first.emplace(jobs[k].hash, k).first->second;
    const std::string folder = cache_ + "/" + jobs[k].hash;
    if (fs::exists(folder + ".done")) {
      ok[k] = finished[k] = true;
      ++cached;
    } else if (jobs[k].product == "shear.csv" && store_.has(jobs[k].hash)) {
      // From the result store: its shear record goes into the cache as if it had run here.
      fs::create_directories(folder);
      {
        std::ofstream out(folder + "/shear.csv.tmp", std::ios::binary);
        out << store_.text(jobs[k].hash);
      }
      fs::rename(folder + "/shear.csv.tmp", folder + "/shear.csv");
      std::ofstream(folder + ".done") << "ok (result store)\n";
      ok[k] = finished[k] = true;
      ++stored;
    }
  }
  // A job still to do; a specimen only where a shear run still to do needs it (the runs of a
  // stored or cached specimen do not).
  std::vector<bool> needed(jobs.size(), false);
  for (std::size_t k = 0; k < jobs.size(); ++k)
    if (!finished[k] && jobs[k].after != SIZE_MAX) needed[same[jobs[k].after]] = true;
  for (std::size_t k = 0; k < jobs.size(); ++k)
    if (!finished[k] && same[k] == k && (jobs[k].product != "specimen.ckpt" || needed[k])) todo.push_back(k);
  cached_ += cached;
  from_store_ += stored;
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
      // Serial: executable run.prm; on N ranks: mpirun -np N [--allow-run-as-root] executable
      // run.prm (Open MPI refuses root unless told: a root shell, containers, CI).
      const std::string np = std::to_string(ranks_);
      std::vector<const char*> argv;
      if (ranks_ > 1) {
        argv = {"mpirun", "-np", np.c_str()};
        if (geteuid() == 0) argv.push_back("--allow-run-as-root");
      }
      argv.insert(argv.end(), {executable_.c_str(), prm.c_str(), nullptr});
      execvp(argv[0], const_cast<char* const*>(argv.data()));
      _exit(127);
    }
    if (pid < 0) throw InputError("cannot start " + executable_);
    running[pid] = k;
    ++started_;
  };
  auto progress = [&]() {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log_ << "diagnose: simulations " << done << "/" << todo.size() << " run" << (cached ? ", " : "")
         << (cached ? std::to_string(cached) + " cached" : "")
         << (stored ? ", " + std::to_string(stored) + " from the result store" : "")
         << (failed ? ", " + std::to_string(failed) + " failed" : "")
         << ", " << static_cast<int>(t) << " s"
         // The wall time per finished job so far, times the jobs left (the jobs in flight count).
         << (done > 0 && done < todo.size()
                 ? ", ETA " + dem::format_duration(t / double(done) * double(todo.size() - done))
                 : "")
         << std::endl;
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
      // Recording: the store is written every 5 minutes of a long run too, so that a run stopped
      // part way keeps what it made in the store as well as in the cache.
      if (!store_path_.empty()) {
        record(jobs[k]);
        if (std::chrono::steady_clock::now() - last_write_ > std::chrono::minutes(5)) write_store();
      }
    } else {
      ++failed;
      log_ << "diagnose: a run failed (" << folder << ".log: " << last_line(folder + ".log") << ")" << std::endl;
    }
    progress();
  }
  for (std::size_t k = 0; k < jobs.size(); ++k) ok[k] = ok[same[k]];
  if (!store_path_.empty()) {
    for (std::size_t k = 0; k < jobs.size(); ++k)
      if (ok[k]) record(jobs[k]);
    write_store();
  }
  return ok;
}

void ProcessRunner::record(const Job& j) {
  if (j.product == "shear.csv" &&
      store_.add_file(j.hash, folder_of(j) + "/shear.csv", fs::path(baseline_).filename().string(), keyed_text(j.text)))
    ++unwritten_;
}

void ProcessRunner::write_store() {
  if (!unwritten_) return;
  store_.write(store_path_, "recorded by diagnose (Diagnosis/record results); each run names its baseline and parameters");
  log_ << "diagnose: " << unwritten_ << " run(s) added to the result store " << store_path_ << " (" << store_.size()
       << " in all)" << std::endl;
  unwritten_ = 0;
  last_write_ = std::chrono::steady_clock::now();
}

void ProcessRunner::use_result_store(const std::string& path, bool record) {
  if (path.empty()) {
    if (record) throw InputError("Diagnosis/record results = true needs a Diagnosis/result store file to record into");
    return;
  }
  if (!record || fs::exists(path)) store_.read(path);
  if (record) store_path_ = fs::absolute(path).lexically_normal().string();
}

std::vector<ProcessRunner::Job> ProcessRunner::plan(const std::vector<RunSpec>& runs, std::vector<std::size_t>& job_of) const {
  // One job list: the specimens first (every specimen through one preparation path: the
  // baseline with the run's preparation-stage settings, stopped just after preparation), then
  // the runs that shear them once they exist. A shear-stage run shears the shared specimen of
  // its (seed, normal stress); a preparation-stage run the specimen prepared with its own
  // settings. With the settings at the baseline's values the preparation is the baseline's
  // entry for entry, so magnitude 0 of a preparation-stage effect is the baseline run.
  std::vector<Job> jobs;
  std::map<std::string, std::size_t> prep_of;
  std::vector<std::size_t> specimen_job(runs.size(), SIZE_MAX);
  job_of.assign(runs.size(), SIZE_MAX);
  for (std::size_t k = 0; k < runs.size(); ++k) {
    RunSpec p;
    p.seed = runs[k].seed;
    p.normal_stress_kPa = runs[k].normal_stress_kPa;
    p.settings = {{"Shear/displacement", "1e-5"}, {"Shear/record interval", "5e-6"}};
    if (runs[k].own_preparation) p.settings.insert(p.settings.end(), runs[k].settings.begin(), runs[k].settings.end());
    const std::string text = parameter_text(p, "");
    const std::string hash = cache_key(text);
    const auto [it, fresh] = prep_of.emplace(hash, jobs.size());
    if (fresh) jobs.push_back({hash, text, "specimen.ckpt"});
    specimen_job[k] = it->second;
  }
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const std::size_t dep = specimen_job[k];
    const std::string text = parameter_text(runs[k], cache_ + "/" + jobs[dep].hash + "/specimen.ckpt");
    job_of[k] = jobs.size();
    jobs.push_back({cache_key(text), text, "shear.csv", dep});
  }
  return jobs;
}

std::vector<std::optional<SimCurve>> ProcessRunner::run(const std::vector<RunSpec>& runs) {
  std::vector<std::size_t> job_of;
  const std::vector<Job> jobs = plan(runs, job_of);
  const auto ok = execute(jobs);
  std::vector<std::optional<SimCurve>> out(runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    if (!ok[job_of[k]]) continue;
    try {
      const std::string f = cache_ + "/" + jobs[job_of[k]].hash + "/shear.csv";
      SimCurve c = sim_curve(read_shear_curve_csv(f));
      // The tilt in the shear plane: about y, the lower ring moving along +x (docs/diagnosis.md).
      std::ifstream head(f);
      std::string line;
      std::getline(head, line);
      if (line.find("cap_tilt_y_rad") != std::string::npos)
        c.cap_tilt_rad = read_shear_curve_csv(f, "shear_displacement_mm", "cap_tilt_y_rad", "").shear_stress_kPa;
      if (line.find("void_ratio") != std::string::npos) {
        const auto e = read_shear_curve_csv(f, "shear_displacement_mm", "void_ratio", "").shear_stress_kPa;
        if (!e.empty()) c.void_ratio = e.front();
      }
      out[k] = std::move(c);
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

// The baseline run with several effects at once (each at its magnitude, in its own units):
// their settings in order, a preparation of its own if any of them needs one.
RunSpec combined_run(const std::vector<std::pair<const Effect*, double>>& effects, double stress,
                     std::uint64_t seed) {
  RunSpec r = effect_run(nullptr, 0, stress, seed);
  for (const auto& [e, m] : effects) {
    const RunSpec one = effect_run(e, m, stress, seed);
    r.settings.insert(r.settings.end(), one.settings.begin(), one.settings.end());
    r.own_preparation = r.own_preparation || one.own_preparation;
  }
  return r;
}

// Index of the effect named `name` in lib.effects (lib.effects.size() if none).
std::size_t effect_index(const EnsembleLibrary& lib, const std::string& name) {
  return static_cast<std::size_t>(
      std::find_if(lib.effects.begin(), lib.effects.end(), [&](const Effect* x) { return x->name == name; }) -
      lib.effects.begin());
}

// Curves per stress of the runs [first, first + n), or nothing if one failed.
std::optional<std::vector<std::pair<double, ShearCurve>>> gather(const std::vector<std::optional<SimCurve>>& c,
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

// ---------------------------------------------------------------------------------------------
// Ensemble method
// ---------------------------------------------------------------------------------------------

namespace analysis {
namespace {

// Offset of the instrument-noise streams of the ensemble runs (apart from the blind cases').
constexpr std::uint64_t kNoiseStream = 7000001;

// Realised shrink counted as agreeing with the predicted one within this fraction (issue 13).
constexpr double kShrinkTolerance = 0.15;

// Binomial coefficient C(n, k) as a double (small arguments).
double choose(std::size_t n, std::size_t k) {
  double c = 1;
  for (std::size_t i = 1; i <= k; ++i) c = c * static_cast<double>(n - k + i) / static_cast<double>(i);
  return c;
}

// A curve as an instrument records it: Gaussian load-cell, transducer and tilt-gauge noise added
// per sample.
SimCurve with_noise(SimCurve c, const MeasurementNoise& noise, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (auto& t : c.shear_stress_kPa) t += noise.stress_kPa * g(rng);
  for (auto& v : c.vertical_mm) v += noise.vertical_mm * g(rng);
  for (auto& a : c.cap_tilt_rad) a += noise.tilt_rad * g(rng);
  return c;
}

using StressCurves = std::vector<std::pair<double, SimCurve>>;

// The curves of the runs [first, first + stresses) with the instrument noise added (stream
// rng_seed), or nothing if one failed.
std::optional<StressCurves> noisy_curves(const std::vector<std::optional<SimCurve>>& curves, std::size_t first,
                                         const std::vector<double>& stresses, const MeasurementNoise& noise,
                                         std::uint64_t rng_seed) {
  std::mt19937_64 rng(rng_seed);
  StressCurves out;
  for (std::size_t s = 0; s < stresses.size(); ++s) {
    if (!curves[first + s]) return std::nullopt;
    out.emplace_back(stresses[s], with_noise(*curves[first + s], noise, rng));
  }
  return out;
}

std::string key_of(double stress, const std::string& feature) {
  Target t;
  t.normal_stress_kPa = stress;
  t.feature = feature;
  return t.key();
}

// The observables `keys` of one seed's (noisy) curves: curve features, tilt features where the
// curves carry a tilt, and the principal-component scores in the library's bases (if any).
// nullopt if one is missing or a curve is unusable.
std::optional<Eigen::VectorXd> observe(const StressCurves& c, const std::vector<std::string>& keys,
                                       const FeatureSettings& feat, const std::vector<CurveBasis>& bases,
                                       const std::vector<double>& span_mm) {
  FeatureMap m;
  try {
    std::vector<std::pair<double, std::vector<double>>> per;
    for (const auto& [st, cv] : c) {
      auto v = curve_feature_values(cv, feat);
      if (!cv.cap_tilt_rad.empty()) {
        const auto t = tilt_feature_values(cv, cv.cap_tilt_rad, feat);
        v.insert(v.end(), t.begin(), t.end());
      }
      per.emplace_back(st, std::move(v));
    }
    m = feature_map(per);
    for (std::size_t j = 0; j < bases.size() && j < c.size(); ++j) {
      const auto r = resampled_curve(c[j].second, span_mm[j], kCurveGridPoints, feat.smoothing_mm);
      const Eigen::VectorXd z = curve_scores(bases[j], Eigen::Map<const Eigen::VectorXd>(r.data(), static_cast<Eigen::Index>(r.size())));
      for (Eigen::Index k = 0; k < z.size(); ++k) m[key_of(c[j].first, pc_feature_name(static_cast<std::size_t>(k)))] = z(k);
    }
  } catch (const InputError&) {
    return std::nullopt;
  }
  Eigen::VectorXd v(static_cast<Eigen::Index>(keys.size()));
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const auto it = m.find(keys[k]);
    if (it == m.end() || !std::isfinite(it->second)) return std::nullopt;
    v(static_cast<Eigen::Index>(k)) = it->second;
  }
  return v;
}

Eigen::MatrixXd stack(const std::vector<Eigen::VectorXd>& rows, Eigen::Index cols) {
  Eigen::MatrixXd X(static_cast<Eigen::Index>(rows.size()), cols);
  for (std::size_t k = 0; k < rows.size(); ++k) X.row(static_cast<Eigen::Index>(k)) = rows[k].transpose();
  return X;
}

// The feature name and stress of a key "feature @ S kPa".
std::string feature_of_key(const std::string& key) { return key.substr(0, key.find(" @ ")); }

// The effect models over the observables idx of the library, compared with lab means of n
// replicates: each prediction's covariance also holds what the effect's wider realisation
// scatter at u adds to the lab mean's (scatter_excess; none for n = 0).
std::vector<EffectModel> models(const EnsembleLibrary& lib, const std::vector<Eigen::Index>& idx, std::size_t n) {
  std::vector<EffectModel> out;
  const Eigen::MatrixXd sigma0 = lib.noise.covariance(idx, idx);
  for (std::size_t k = 0; k < lib.effects.size(); ++k) {
    const QuadraticEmulator* em = &lib.emulators[k];
    const Effect* e = lib.effects[k];
    out.push_back({e->name,
                   [&lib, k, em, idx, n, sigma0](double u) {
                     const EmulatorPrediction p = lib.predict(k, u);
                     EmulatorPrediction q{p.mean(idx), p.covariance(idx, idx)};
                     if (n > 0) {
                       const Eigen::VectorXd sd = em->realisation_sd(u);
                       if (sd.size() > 0) q.covariance += scatter_excess(sigma0, sd(idx), n);
                     }
                     return q;
                   },
                   [e](double u) { return e->from_unit(u); }});
  }
  return out;
}

// Threshold of T from the held-out baseline seeds in sets of n, over the observables idx.
// The discrepancy of the observables idx: the relative offsets times the baseline mean, and
// the diagonal covariance of the discrepancy (zero where the settings name no feature of an
// observable); a reference model's correction adds its offset and variance.
std::pair<Eigen::VectorXd, Eigen::MatrixXd> discrepancy_terms(const EnsembleLibrary& lib, const std::vector<Eigen::Index>& idx,
                                                              const EnsembleSettings& e) {
  const auto p = static_cast<Eigen::Index>(idx.size());
  Eigen::VectorXd offset = Eigen::VectorXd::Zero(p);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(p, p);
  if (lib.reference_offset.size() == static_cast<Eigen::Index>(lib.keys.size()))
    for (Eigen::Index k = 0; k < p; ++k) {
      offset(k) += lib.reference_offset(idx[static_cast<std::size_t>(k)]);
      D(k, k) += lib.reference_variance(idx[static_cast<std::size_t>(k)]);
    }
  for (Eigen::Index k = 0; k < p; ++k) {
    const std::string f = feature_of_key(lib.keys[static_cast<std::size_t>(idx[static_cast<std::size_t>(k)])]);
    for (const auto& d : e.discrepancy)
      if (d.feature == f) {
        const double m = lib.noise.mean(idx[static_cast<std::size_t>(k)]);
        offset(k) += d.offset * m;
        D(k, k) += d.sd * d.sd * m * m;
      }
  }
  return {offset, D};
}

// The null data sets are held-out baseline means plus, with a discrepancy, a draw of it (the
// data are the model's plus the discrepancy; the offset is taken off the data beforehand).
double ensemble_threshold(const EnsembleLibrary& lib, const std::vector<Eigen::Index>& idx, std::size_t n,
                          const EnsembleSettings& e) {
  const auto sets = heldout_means(lib.heldout(Eigen::all, idx), n, e.max_null_sets);
  const auto mods = models(lib, idx, n);
  const Eigen::MatrixXd sigma = lib.noise.covariance(idx, idx);
  const Eigen::VectorXd mu0 = lib.noise.mean(idx);
  const Eigen::MatrixXd c0 = sigma / static_cast<double>(lib.noise.ensemble);
  const Eigen::MatrixXd D = discrepancy_terms(lib, idx, e).second;
  const Eigen::VectorXd dsd = D.diagonal().cwiseSqrt();
  std::mt19937_64 rng(kNoiseStream + 17);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> t;
  for (const auto& y : sets) {
    Eigen::VectorXd yd = y;
    for (Eigen::Index k = 0; k < yd.size(); ++k)
      if (dsd(k) > 0) yd(k) += dsd(k) * g(rng);
    t.push_back(attribution_statistic(mods, mu0, c0, {yd, sigma / static_cast<double>(n) + D}));
  }
  return null_threshold(t, e.false_rate);
}

std::vector<Eigen::Index> key_indices(const EnsembleLibrary& lib, const std::vector<std::string>& keys) {
  std::vector<Eigen::Index> idx;
  for (const auto& k : keys) {
    const auto it = std::find(lib.keys.begin(), lib.keys.end(), k);
    if (it == lib.keys.end()) throw InputError("observable '" + k + "' is not in the ensemble (built at other stresses)");
    idx.push_back(static_cast<Eigen::Index>(it - lib.keys.begin()));
  }
  return idx;
}

}  // namespace

std::vector<EnsembleSettings::Discrepancy> parse_discrepancy(const std::string& text, const std::string& where) {
  std::vector<EnsembleSettings::Discrepancy> out;
  std::stringstream items(text);
  std::string item;
  const auto& known = curve_feature_names();
  while (std::getline(items, item, ',')) {
    std::istringstream w(item);
    std::string name, a, b, extra;
    if (!(w >> name)) continue;
    EnsembleSettings::Discrepancy d;
    d.feature = name;
    if (!(w >> a >> b) || (w >> extra) || !csv::parse_double(a, d.offset) || !csv::parse_double(b, d.sd))
      throw InputError(where + ": '" + std::string(csv::trim(item)) +
                       "' is not 'feature offset sd' (relative to the baseline mean, e.g. 'peak -0.05 0.03')");
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw InputError(where + ": unknown feature '" + name + "'. known: " + list);
    }
    if (!(d.sd >= 0) || !(d.offset > -1))
      throw InputError(where + ": " + name + ": offset " + fmt(d.offset) + " and sd " + fmt(d.sd) +
                       ": the offset must exceed -1 and the sd be at least 0 (fractions of the baseline mean)");
    out.push_back(d);
  }
  return out;
}

void check_ensemble_settings(const EnsembleSettings& e, const std::string& where) {
  if (e.noise_seeds < kMinNoiseEnsemble)
    throw InputError(where + "/noise seeds = " + std::to_string(e.noise_seeds) + ": the noise model needs at least " +
                     std::to_string(kMinNoiseEnsemble) + " baseline seeds per normal stress");
  if (e.magnitudes < kMinEmulatorMagnitudes)
    throw InputError(where + "/magnitudes = " + std::to_string(e.magnitudes) + ": an emulator needs at least " +
                     std::to_string(kMinEmulatorMagnitudes) + " magnitudes per effect");
  if (e.seeds < 2) throw InputError(where + "/seeds = " + std::to_string(e.seeds) + ": a design point needs at least 2 seeds");
  if (e.seeds > e.noise_seeds)
    throw InputError(where + "/seeds = " + std::to_string(e.seeds) + " exceeds the " + std::to_string(e.noise_seeds) +
                     " noise seeds (the design points shear the noise model's first specimens)");
  if (e.replicates < 2)
    throw InputError(where + ": " + std::to_string(e.replicates) + " lab replicates; the ensemble method needs at least 2");
  if (e.realise_seeds == 1 || e.realise_seeds > e.noise_seeds)
    throw InputError(where + "/realise seeds = " + std::to_string(e.realise_seeds) +
                     ": 0 (not realised) or 2 to the " + std::to_string(e.noise_seeds) +
                     " noise seeds (the realised runs are paired with the noise model's specimens)");
  if (!(e.false_rate > 0 && e.false_rate < 1)) throw InputError(where + "/false attribution rate must lie in (0, 1)");
  const double sets = std::min(choose(e.heldout_seeds, e.replicates), static_cast<double>(e.max_null_sets));
  if (sets + 1 < 1.0 / e.false_rate)
    throw InputError(where + "/held-out seeds = " + std::to_string(e.heldout_seeds) + ": sets of " +
                     std::to_string(e.replicates) + " give " + std::to_string(static_cast<long>(sets)) +
                     " null data sets; the false-attribution rate " + fmt(e.false_rate) + " needs at least " +
                     std::to_string(static_cast<long>(std::ceil(1.0 / e.false_rate - 1.0 - 1e-9))));
  if (e.pair_test_realised && e.realise_seeds < 2)
    throw InputError(where + "/pair threshold = realised: needs realise seeds >= 2 (the best effect and the pair are run "
                     "at their modes on those seeds), got " + std::to_string(e.realise_seeds));
}

std::vector<std::string> all_feature_keys(const std::vector<double>& stresses, bool tilt) {
  std::vector<std::string> keys;
  std::vector<std::string> names = curve_feature_names();
  if (tilt) names.insert(names.end(), tilt_feature_names().begin(), tilt_feature_names().end());
  for (double s : stresses)
    for (const auto& f : names) {
      Target t;
      t.normal_stress_kPa = s;
      t.feature = f;
      keys.push_back(t.key());
    }
  return keys;
}

EnsembleLibrary build_ensemble_library(const std::vector<std::string>& keys, const std::vector<double>& stresses,
                                       const std::vector<Effect>& effects, const FeatureSettings& feat,
                                       const MeasurementNoise& noise, const EnsembleSettings& e,
                                       SimulationRunner& runner, std::ostream& log) {
  check_ensemble_settings(e, "Ensemble");
  EnsembleLibrary lib;
  lib.normal_stresses_kPa = stresses;
  lib.seeds = e.seeds;
  lib.features = feat;
  lib.instrument = noise;
  lib.first_seed = e.first_seed;
  std::vector<RunSpec> specs;
  const std::size_t base_seeds = e.noise_seeds + e.heldout_seeds;
  for (std::size_t s = 0; s < base_seeds; ++s)
    for (double st : stresses) specs.push_back(effect_run(nullptr, 0, st, e.first_seed + s));
  for (const Effect& ef : effects) {
    lib.design_magnitudes.emplace_back();
    for (std::size_t j = 0; j < e.magnitudes; ++j)
      lib.design_magnitudes.back().push_back(ef.from_unit(double(j) / double(e.magnitudes - 1)));
  }
  for (std::size_t k = 0; k < effects.size(); ++k)
    for (double m : lib.design_magnitudes[k])
      for (std::size_t s = 0; s < e.seeds; ++s)
        for (double st : stresses) specs.push_back(effect_run(&effects[k], m, st, e.first_seed + s));
  log << "diagnose: ensemble of " << specs.size() << " simulations (" << base_seeds << " baseline seeds, "
      << effects.size() << " effects x " << e.magnitudes << " magnitudes x " << e.seeds << " seeds, x "
      << stresses.size() << " normal stress" << (stresses.size() > 1 ? "es" : "") << ")" << std::endl;
  const auto curves = runner.run(specs);
  lib.simulations = specs.size();
  // The baseline seeds' curves as the instrument records them; the noise stream of a run is
  // kNoiseStream + its index, so the realised shrink can repeat the noise of a seed.
  std::vector<std::optional<StressCurves>> base(base_seeds);
  for (std::size_t s = 0; s < base_seeds; ++s)
    base[s] = noisy_curves(curves, s * stresses.size(), stresses, noise, kNoiseStream + s * stresses.size());
  lib.keys = keys;
  if (e.components > 0) {
    // Principal components per stress from the noise seeds' resampled curves, on the span all of
    // them reach; the columns' floors are the load-cell and transducer noise.
    for (std::size_t j = 0; j < stresses.size(); ++j) {
      double span = std::numeric_limits<double>::infinity();
      for (std::size_t s = 0; s < e.noise_seeds; ++s)
        if (base[s]) span = std::min(span, (*base[s])[j].second.displacement_mm.back());
      std::vector<Eigen::VectorXd> rows;
      for (std::size_t s = 0; s < e.noise_seeds; ++s) {
        if (!base[s]) continue;
        try {
          const auto r = resampled_curve((*base[s])[j].second, span, kCurveGridPoints, feat.smoothing_mm);
          rows.push_back(Eigen::Map<const Eigen::VectorXd>(r.data(), static_cast<Eigen::Index>(r.size())));
        } catch (const InputError& err) {
          log << "diagnose: principal components at " << fmt(stresses[j]) << " kPa: " << err.what() << std::endl;
        }
      }
      Eigen::VectorXd floor(static_cast<Eigen::Index>(2 * kCurveGridPoints));
      floor.head(kCurveGridPoints).setConstant(noise.stress_kPa);
      floor.tail(kCurveGridPoints).setConstant(noise.vertical_mm);
      lib.bases.push_back(fit_curve_basis(stack(rows, floor.size()), e.components, floor));
      lib.span_mm.push_back(span);
      for (std::size_t k = 0; k < e.components; ++k) lib.keys.push_back(key_of(stresses[j], pc_feature_name(k)));
    }
  }
  const auto p = static_cast<Eigen::Index>(lib.keys.size());
  lib.floor.resize(p);
  for (Eigen::Index k = 0; k < p; ++k)
    lib.floor(k) = noise_floor(feature_of_key(lib.keys[static_cast<std::size_t>(k)]), noise, feat);
  for (const auto& key : lib.keys) {
    std::size_t j = 0;
    while (j < stresses.size() && key_of(stresses[j], feature_of_key(key)) != key) ++j;
    lib.key_stress.push_back(j);  // stresses.size(): a key of no stress (none in practice)
  }
  std::vector<Eigen::VectorXd> noise_rows, held_rows;
  for (std::size_t s = 0; s < base_seeds; ++s) {
    if (!base[s]) continue;
    if (auto v = observe(*base[s], lib.keys, feat, lib.bases, lib.span_mm)) {
      if (s < e.noise_seeds) lib.noise_row_seed.push_back(s);
      (s < e.noise_seeds ? noise_rows : held_rows).push_back(*v);
    }
  }
  lib.noise = fit_noise_model(stack(noise_rows, p), lib.floor, kMinNoiseEnsemble,
                              "the noise model (" + std::to_string(noise_rows.size()) + " of " +
                                  std::to_string(e.noise_seeds) + " baseline seeds ran)");
  lib.noise_rows = stack(noise_rows, p);
  lib.heldout = stack(held_rows, p);
  if (lib.heldout.rows() > 0) {
    const HeldoutCalibration hc = heldout_calibration(lib.noise, lib.heldout);
    log << "diagnose: the noise model on " << hc.rows << " held-out seeds: squared whitened distance / p (1 + 1/N) = "
        << fmt(hc.whole) << " over the " << hc.observables << " observables, " << fmt(hc.marginal)
        << " one at a time (about 1 where its covariance is right)" << std::endl;
  }
  // The void ratio reached: the baseline's per stress over the noise seeds, and each design run's
  // shift from it.
  for (std::size_t j = 0; j < stresses.size(); ++j) {
    double sum = 0.0, sum2 = 0.0;
    std::size_t n = 0;
    for (std::size_t s = 0; s < e.noise_seeds; ++s) {
      const auto& cv = curves[s * stresses.size() + j];
      if (cv && std::isfinite(cv->void_ratio)) sum += cv->void_ratio, sum2 += cv->void_ratio * cv->void_ratio, ++n;
    }
    const double mean = n ? sum / double(n) : std::numeric_limits<double>::quiet_NaN();
    lib.baseline_void_ratio.push_back(mean);
    lib.baseline_void_ratio_sd.push_back(n > 1 ? std::sqrt(std::max(0.0, (sum2 - double(n) * mean * mean) / double(n - 1)))
                                               : std::numeric_limits<double>::quiet_NaN());
  }
  std::size_t at = base_seeds * stresses.size();
  for (std::size_t k = 0; k < effects.size(); ++k) {
    const Effect& ef = effects[k];
    std::vector<EnsembleLibrary::VoidRatioReached> reached;
    for (std::size_t j = 0; j < e.magnitudes; ++j) {
      EnsembleLibrary::VoidRatioReached v;
      v.u = double(j) / double(e.magnitudes - 1);
      double sum = 0.0, sum2 = 0.0;
      for (std::size_t s = 0; s < e.seeds; ++s)
        for (std::size_t i = 0; i < stresses.size(); ++i) {
          const auto& cv = curves[at + (j * e.seeds + s) * stresses.size() + i];
          if (!cv || !std::isfinite(cv->void_ratio) || !std::isfinite(lib.baseline_void_ratio[i])) continue;
          const double d = cv->void_ratio - lib.baseline_void_ratio[i];
          sum += d, sum2 += d * d, ++v.runs;
        }
      if (v.runs) v.mean_shift = sum / double(v.runs);
      if (v.runs > 1) v.sd = std::sqrt(std::max(0.0, (sum2 - double(v.runs) * v.mean_shift * v.mean_shift) / double(v.runs - 1)));
      if (v.runs) reached.push_back(v);
    }
    // A prior on the void ratio reached (item 5): the effect's unit scale becomes Delta e, each
    // design magnitude placed at the mean shift its runs reached; the emulator is fitted on it.
    const Effect* used = &ef;
    if (ef.void_ratio_prior) {
      if (reached.size() != e.magnitudes)
        throw InputError("effect " + ef.name + ": the void-ratio prior needs the void ratio reached at every design "
                         "magnitude; " + std::to_string(reached.size()) + " of " + std::to_string(e.magnitudes) +
                         " have runs that recorded it");
      std::vector<double> cu, shift;
      for (const auto& v : reached) cu.push_back(v.u), shift.push_back(v.mean_shift);
      auto mapped = std::make_shared<Effect>(ef);
      set_void_ratio_map(*mapped, cu, shift);
      for (auto& v : reached) v.u = mapped->to_unit(ef.from_unit(v.u));
      std::sort(reached.begin(), reached.end(), [](const auto& a, const auto& b) { return a.u < b.u; });
      lib.mapped_effects.push_back(mapped);
      used = mapped.get();
      log << "diagnose: " << ef.name << ": prior on the void ratio reached, " << ef.prior_text() << "; the design reached";
      for (std::size_t j = 0; j < shift.size(); ++j) log << " " << fmt(shift[j], 3);
      log << std::endl;
    }
    lib.void_ratio_reached.push_back(std::move(reached));
    std::vector<double> u;
    std::vector<std::size_t> seed_of;  // the design's seeds share their specimens over the magnitudes
    std::vector<Eigen::VectorXd> rows;
    for (std::size_t j = 0; j < e.magnitudes; ++j)
      for (std::size_t s = 0; s < e.seeds; ++s, at += stresses.size()) {
        const auto c = noisy_curves(curves, at, stresses, noise, kNoiseStream + at);
        if (!c) continue;
        if (auto v = observe(*c, lib.keys, feat, lib.bases, lib.span_mm)) {
          u.push_back(used->to_unit(lib.design_magnitudes[k][j]));
          seed_of.push_back(s);
          rows.push_back(*v);
        }
      }
    lib.effects.push_back(used);
    lib.emulators.emplace_back(u, stack(rows, p), lib.floor, "the emulator of " + ef.name,
                               e.seed_blocks ? seed_of : std::vector<std::size_t>{});
    if (e.seed_blocks) {
      // How much of the emulator's error the shared specimens make: the median over the
      // observables of Sigma_a's share of one run's variance.
      const QuadraticEmulator& em = lib.emulators.back();
      std::vector<double> share;
      for (Eigen::Index i = 0; i < p; ++i) {
        const double a = em.block_covariance()(i, i), w = em.residual_covariance()(i, i);
        if (a + w > 0) share.push_back(a / (a + w));
      }
      if (!share.empty()) {
        std::nth_element(share.begin(), share.begin() + static_cast<std::ptrdiff_t>(share.size() / 2), share.end());
        log << "diagnose: " << ef.name << ": the seeds' shared specimens carry " << fmt(100.0 * share[share.size() / 2], 2)
            << " % of a run's variance (median over the observables)" << std::endl;
      }
    }
  }
  std::vector<Eigen::Index> all(static_cast<std::size_t>(p));
  for (Eigen::Index k = 0; k < p; ++k) all[static_cast<std::size_t>(k)] = k;
  const auto mods = models(lib, all, 0);
  for (const auto& m : mods)
    lib.detectability.push_back(smallest_detectable(m.emulator, lib.noise.mean, lib.noise.sd(), 2.0, lib.keys));
  return lib;
}

EmulatorPrediction EnsembleLibrary::predict(std::size_t k, double u) const {
  EmulatorPrediction q = emulators[k].predict(u);
  if (reference_scale.empty()) return q;
  const ReferenceScale& r = reference_scale[k];
  const Eigen::Index p = q.mean.size();
  const Eigen::VectorXd shift = q.mean - noise.mean;
  Eigen::VectorXd rho(p), var(p);
  for (Eigen::Index i = 0; i < p; ++i) {
    const std::size_t j = key_stress[static_cast<std::size_t>(i)];
    rho(i) = j < r.rho.size() ? r.rho[j] : 1.0;
    var(i) = j < r.rho.size() ? r.rho_sd[j] * r.rho_sd[j] : 0.0;
  }
  q.mean = noise.mean + rho.cwiseProduct(shift);
  q.covariance = rho.asDiagonal() * q.covariance * rho.asDiagonal();
  for (Eigen::Index a = 0; a < p; ++a)
    for (Eigen::Index b = 0; b < p; ++b)
      if (key_stress[static_cast<std::size_t>(a)] == key_stress[static_cast<std::size_t>(b)])
        q.covariance(a, b) += var(a) * shift(a) * shift(b);
  return q;
}

void correct_to_reference(EnsembleLibrary& lib, const std::string& name, std::size_t seeds, SimulationRunner& runner,
                          std::ostream& log, std::size_t effect_seeds) {
  const auto& st = lib.normal_stresses_kPa;
  if (effect_seeds > seeds)
    throw InputError("the reference model " + name + ": " + std::to_string(effect_seeds) + " effect seeds, more than its " +
                     std::to_string(seeds) + " baseline seeds (the effect runs pair with the baseline runs of their seeds)");
  const auto p = static_cast<Eigen::Index>(lib.keys.size());
  std::vector<RunSpec> specs;
  for (std::size_t s = 0; s < seeds; ++s)
    for (double x : st) specs.push_back(effect_run(nullptr, 0, x, lib.first_seed + s));
  // Each effect at the design magnitude whose emulated shift, whitened by the seed sd, is largest.
  std::vector<std::size_t> chosen;
  if (effect_seeds > 0)
    for (std::size_t k = 0; k < lib.effects.size(); ++k) {
      const auto& design = lib.design_magnitudes.at(k);
      std::size_t best = 0;
      double best_size = -1.0;
      for (std::size_t j = 0; j < design.size(); ++j) {
        const Eigen::VectorXd z = (lib.emulators[k].predict(lib.effects[k]->to_unit(design[j])).mean - lib.noise.mean)
                                      .cwiseQuotient(lib.noise.sd());
        if (z.squaredNorm() > best_size) best_size = z.squaredNorm(), best = j;
      }
      chosen.push_back(best);
      for (std::size_t s = 0; s < effect_seeds; ++s)
        for (double x : st) specs.push_back(effect_run(lib.effects[k], design[best], x, lib.first_seed + s));
    }
  log << "diagnose: reference model " << name << ": " << seeds << " baseline seeds x " << st.size() << " normal stress"
      << (st.size() > 1 ? "es" : "");
  if (effect_seeds > 0) log << ", each of " << lib.effects.size() << " effects at one magnitude on " << effect_seeds << " of them";
  log << std::endl;
  const auto curves = runner.run(specs);
  // Seed s's observables (nullopt if its runs failed), with the instrument noise stream of the
  // library's baseline seed s; `at` is the index of its first run in specs.
  auto observed = [&](std::size_t at, std::size_t s) -> std::optional<Eigen::VectorXd> {
    const auto c = noisy_curves(curves, at, st, lib.instrument, kNoiseStream + s * st.size());
    if (!c) return std::nullopt;
    return observe(*c, lib.keys, lib.features, lib.bases, lib.span_mm);
  };
  std::vector<std::optional<Eigen::VectorXd>> base(seeds);
  std::vector<Eigen::VectorXd> rows;
  for (std::size_t s = 0; s < seeds; ++s) {
    base[s] = observed(s * st.size(), s);
    if (base[s]) rows.push_back(*base[s]);
  }
  if (rows.size() < 2)
    throw InputError("the reference model " + name + ": " + std::to_string(rows.size()) + " of " + std::to_string(seeds) +
                     " baseline seeds ran; its offset needs at least 2");
  const Eigen::MatrixXd R = stack(rows, p);
  const Eigen::VectorXd mean = R.colwise().mean().transpose();
  const Eigen::MatrixXd centred = R.rowwise() - mean.transpose();
  const Eigen::VectorXd var = centred.colwise().squaredNorm().transpose() / static_cast<double>(R.rows() - 1);
  lib.reference_offset = mean - lib.noise.mean;
  lib.reference_variance = var / static_cast<double>(R.rows()) +
                           lib.noise.covariance.diagonal() / static_cast<double>(lib.noise.ensemble);
  lib.reference_model = name;
  lib.reference_seeds = static_cast<std::size_t>(R.rows());
  lib.reference_scale.clear();
  if (effect_seeds == 0) return;
  // The library's noise correlation (the paired differences are assumed to share it).
  const Eigen::VectorXd sd0 = lib.noise.sd();
  const Eigen::MatrixXd corr = sd0.cwiseInverse().asDiagonal() * lib.noise.covariance * sd0.cwiseInverse().asDiagonal();
  std::vector<EnsembleLibrary::ReferenceScale> scales;
  for (std::size_t k = 0; k < lib.effects.size(); ++k) {
    EnsembleLibrary::ReferenceScale sc;
    sc.magnitude = lib.design_magnitudes[k][chosen[k]];
    std::vector<Eigen::VectorXd> diffs;
    for (std::size_t s = 0; s < effect_seeds; ++s) {
      if (!base[s]) continue;
      const std::size_t at = (seeds + k * effect_seeds + s) * st.size();
      if (const auto v = observed(at, s)) diffs.push_back(*v - *base[s]);
    }
    if (diffs.size() < 2)
      throw InputError("the reference model " + name + ": effect " + lib.effects[k]->name + ": " +
                       std::to_string(diffs.size()) + " of " + std::to_string(effect_seeds) +
                       " paired seeds ran; its scale needs at least 2");
    sc.pairs = diffs.size();
    const Eigen::MatrixXd D = stack(diffs, p);
    const Eigen::VectorXd d_ref = D.colwise().mean().transpose();
    const Eigen::MatrixXd dc = D.rowwise() - d_ref.transpose();
    // Variance of the mean paired difference, floored at two instrument floors' worth.
    const Eigen::VectorXd v_ref =
        (dc.colwise().squaredNorm().transpose() / static_cast<double>(D.rows() - 1)).cwiseMax(2.0 * lib.floor.cwiseAbs2()) /
        static_cast<double>(D.rows());
    const EmulatorPrediction lp = lib.emulators[k].predict(lib.effects[k]->to_unit(sc.magnitude));
    const Eigen::VectorXd d_lib = lp.mean - lib.noise.mean;
    for (std::size_t j = 0; j < st.size(); ++j) {
      std::vector<Eigen::Index> idx;
      for (Eigen::Index i = 0; i < p; ++i)
        if (lib.key_stress[static_cast<std::size_t>(i)] == j) idx.push_back(i);
      const Eigen::VectorXd a = d_lib(idx), b = d_ref(idx), sv = v_ref(idx).cwiseSqrt();
      const Eigen::MatrixXd V = sv.asDiagonal() * corr(idx, idx) * sv.asDiagonal() + lp.covariance(idx, idx);
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(V);
      const Eigen::VectorXd Va = ldlt.solve(a);
      const double info = a.dot(Va) + 1.0, rho = (b.dot(Va) + 1.0) / info;  // prior N(1, 1)
      const Eigen::VectorXd res = b - rho * a;
      sc.rho.push_back(rho);
      sc.rho_sd.push_back(std::sqrt(1.0 / info));
      sc.chi2.push_back(res.dot(ldlt.solve(res)));
      sc.observables.push_back(idx.size());
    }
    log << "diagnose: reference model " << name << ": " << lib.effects[k]->name << " at " << fmt(sc.magnitude, 4) << " ("
        << sc.pairs << " paired seeds): rho";
    for (std::size_t j = 0; j < st.size(); ++j)
      log << (j ? "," : "") << " " << fmt(sc.rho[j], 3) << " +- " << fmt(sc.rho_sd[j], 2) << " at " << fmt(st[j]) << " kPa";
    log << std::endl;
    scales.push_back(std::move(sc));
  }
  lib.reference_scale = std::move(scales);
}

std::vector<Target> pc_targets(const EnsembleLibrary& lib, const std::vector<LabGroup>& groups) {
  std::vector<Target> out;
  if (lib.bases.empty()) return out;
  for (const LabGroup& g : groups) {
    const auto it = std::find_if(lib.normal_stresses_kPa.begin(), lib.normal_stresses_kPa.end(),
                                 [&](double x) { return std::abs(x - g.normal_stress_kPa) <= 1e-9 * x; });
    if (it == lib.normal_stresses_kPa.end())
      throw InputError("lab curves at " + fmt(g.normal_stress_kPa) + " kPa: the ensemble is not built at that stress");
    const std::size_t j = static_cast<std::size_t>(it - lib.normal_stresses_kPa.begin());
    const CurveBasis& b = lib.bases[j];
    Eigen::MatrixXd Z(static_cast<Eigen::Index>(g.curves.size()), b.variances.size());
    for (std::size_t r = 0; r < g.curves.size(); ++r) {
      try {
        const auto x = resampled_curve(g.curves[r], lib.span_mm[j], kCurveGridPoints, lib.features.smoothing_mm);
        Z.row(static_cast<Eigen::Index>(r)) =
            curve_scores(b, Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size()))).transpose();
      } catch (const InputError& e) {
        throw InputError(g.files[r] + ": " + e.what());
      }
    }
    for (Eigen::Index k = 0; k < Z.cols(); ++k) {
      Target t;
      t.normal_stress_kPa = g.normal_stress_kPa;
      t.feature = pc_feature_name(static_cast<std::size_t>(k));
      t.n = g.curves.size();
      t.mean = Z.col(k).mean();
      t.sd = t.n > 1 ? std::sqrt((Z.col(k).array() - t.mean).square().sum() / static_cast<double>(t.n - 1)) : 1.0;
      t.scatter_source = "replicates";
      out.push_back(t);
    }
  }
  return out;
}

EnsembleDiagnosis diagnose_ensemble(const EnsembleLibrary& lib, const std::vector<Target>& targets,
                                    const EnsembleSettings& e) {
  EnsembleDiagnosis out;
  std::vector<std::string> keys;
  std::size_t n = SIZE_MAX;
  for (const auto& t : targets) {
    if (t.n == 0) throw InputError(t.key() + ": the ensemble method needs replicate curves, not a table range");
    keys.push_back(t.key());
    n = std::min(n, t.n);
  }
  if (keys.empty()) throw InputError("no lab targets to diagnose");
  if (n < 2) throw InputError("the ensemble method needs at least 2 lab replicates per normal stress, got " + std::to_string(n));
  const auto idx = key_indices(lib, keys);
  out.replicates = n;
  out.y.resize(static_cast<Eigen::Index>(targets.size()));
  for (std::size_t k = 0; k < targets.size(); ++k) out.y(static_cast<Eigen::Index>(k)) = targets[k].mean;
  EnsembleSettings es = e;
  es.replicates = n;
  out.threshold = ensemble_threshold(lib, idx, n, es);
  const Eigen::MatrixXd sigma = lib.noise.covariance(idx, idx);
  DecisionSettings ds;
  ds.no_effect_threshold = out.threshold;
  ds.pair_threshold = e.pair_threshold;
  // The cutoff for the largest implausibility over these observables (Sidak: the three-sigma
  // rule's rate for the whole vector, not for each observable).
  ds.implausibility_cutoff = implausibility_cutoff(idx.size());
  // With a model discrepancy the data are compared as the model would show them: the offset
  // taken off, the discrepancy's variance added to the lab mean's.
  const auto [offset, D] = discrepancy_terms(lib, idx, e);
  out.offset = offset;
  out.decision = decide(models(lib, idx, n), lib.noise.mean(idx), sigma / static_cast<double>(lib.noise.ensemble),
                        {out.y - offset, sigma / static_cast<double>(n) + D}, ds);
  return out;
}

RealisedRuns realised_runs(const EnsembleLibrary& lib, const std::vector<std::pair<std::size_t, double>>& realised,
                           std::size_t seeds, SimulationRunner& runner, std::ostream& log, const std::string& why) {
  RealisedRuns out;
  // The first `seeds` noise seeds that ran: their baseline rows are the pairs.
  out.seeds = std::min(seeds, lib.noise_row_seed.size());
  const auto& st = lib.normal_stresses_kPa;
  std::vector<RunSpec> specs;
  std::string what;
  for (const auto& [k, u] : realised)
    what += (what.empty() ? "" : " with ") + lib.effects[k]->name + " at " + lib.effects[k]->format(lib.effects[k]->from_unit(u));
  std::vector<std::pair<const Effect*, double>> at_mode;
  for (const auto& [k, u] : realised) at_mode.emplace_back(lib.effects[k], lib.effects[k]->from_unit(u));
  for (std::size_t r = 0; r < out.seeds; ++r)
    for (double x : st) specs.push_back(combined_run(at_mode, x, lib.first_seed + lib.noise_row_seed[r]));
  log << "diagnose: " << why << ": " << what << " on " << out.seeds << " seeds x " << st.size() << " normal stress"
      << (st.size() > 1 ? "es" : "") << std::endl;
  const auto curves = runner.run(specs);
  for (std::size_t r = 0; r < out.seeds; ++r) {
    // The instrument noise of the paired baseline run (common random numbers).
    const std::size_t s = lib.noise_row_seed[r];
    const auto c = noisy_curves(curves, r * st.size(), st, lib.instrument, kNoiseStream + s * st.size());
    if (!c) continue;
    const auto v = observe(*c, lib.keys, lib.features, lib.bases, lib.span_mm);
    if (!v) continue;
    out.effect.push_back(*v);
    out.baseline.push_back(lib.noise_rows.row(static_cast<Eigen::Index>(r)).transpose());
  }
  return out;
}

void realised_pair_test(const EnsembleLibrary& lib, const std::vector<Target>& targets, const EnsembleSettings& e,
                        EnsembleDiagnosis& d, SimulationRunner& runner, std::ostream& log) {
  const Answer a = d.decision.answer;
  if (!e.pair_test_realised || d.decision.partner.empty() || d.decision.partner_log_bayes <= 0 ||
      (a != Answer::one_effect && a != Answer::set))
    return;
  const std::string best = d.decision.set.front();
  const auto fit = std::find_if(d.decision.fits.begin(), d.decision.fits.end(), [&](const EffectFit& f) { return f.effect == best; });
  const auto pair = std::find_if(d.decision.pairs.begin(), d.decision.pairs.end(),
                                 [&](const PairFit& p) { return p.a == best && p.b == d.decision.partner; });
  const std::size_t k = effect_index(lib, best), kb = effect_index(lib, d.decision.partner);
  if (fit == d.decision.fits.end() || pair == d.decision.pairs.end() || k >= lib.effects.size() || kb >= lib.effects.size())
    return;
  const RealisedRuns alone = realised_runs(lib, {{k, fit->u_map}}, e.realise_seeds, runner, log, "pair test, " + best + " alone");
  const RealisedRuns both =
      realised_runs(lib, {{k, pair->u_map}, {kb, pair->v_map}}, e.realise_seeds, runner, log, "pair test, the pair");
  if (alone.effect.size() < 2 || both.effect.size() < 2) {
    log << "diagnose: pair test: fewer than 2 seeds ran; " << best << " alone stands" << std::endl;
    return;
  }
  std::vector<std::string> keys;
  for (const auto& t : targets) keys.push_back(t.key());
  const auto idx = key_indices(lib, keys);
  const Eigen::MatrixXd sigma = lib.noise.covariance(idx, idx);
  const Eigen::MatrixXd c0 = sigma / static_cast<double>(lib.noise.ensemble);
  const Eigen::MatrixXd D = discrepancy_terms(lib, idx, e).second;
  const Eigen::VectorXd y = d.offset.size() == d.y.size() ? Eigen::VectorXd(d.y - d.offset) : d.y;
  // log N(y; realised mean, lab mean's covariance + the realised mean's): the realised mean is
  // the baseline mean plus the seeds' mean paired shift, its covariance the baseline mean's plus
  // the paired shifts' variances / S.
  auto log_likelihood = [&](const RealisedRuns& r) {
    const auto S = static_cast<Eigen::Index>(r.effect.size());
    Eigen::MatrixXd shifts(S, static_cast<Eigen::Index>(idx.size()));
    for (Eigen::Index j = 0; j < S; ++j) shifts.row(j) = (r.effect[static_cast<std::size_t>(j)] - r.baseline[static_cast<std::size_t>(j)])(idx).transpose();
    const Eigen::VectorXd mean = shifts.colwise().mean().transpose();
    const Eigen::VectorXd var = (shifts.rowwise() - mean.transpose()).array().square().colwise().sum().transpose() /
                                static_cast<double>(S - 1);
    Eigen::MatrixXd V = sigma / static_cast<double>(d.replicates) + D + c0;
    V.diagonal() += var / static_cast<double>(S);
    return log_normal_density(y, lib.noise.mean(idx) + mean, V);
  };
  d.pair_test = true;
  d.pair_test_seeds = std::min(alone.effect.size(), both.effect.size());
  d.pair_test_log_ratio = log_likelihood(both) - log_likelihood(alone);
  d.pair_test_cutoff = 0.5 * chi2_one_quantile(1.0 - e.false_rate);
  const bool pair_wins = d.pair_test_log_ratio > d.pair_test_cutoff;
  if (pair_wins) {
    // Decided again with the pair answered: its emulated gain is above 0.
    EnsembleSettings fixed = e;
    fixed.pair_test_realised = false;
    fixed.pair_threshold = 0.0;
    d.decision = diagnose_ensemble(lib, targets, fixed).decision;  // the rest of d is the same
  }
  std::ostringstream w;
  w << " Tested by runs at the modes (" << d.pair_test_seeds << " seeds): the pair's runs fit the data "
    << (d.pair_test_log_ratio > 0 ? "better" : "worse") << " than " << best << "'s alone by a log likelihood ratio of "
    << fmt(d.pair_test_log_ratio) << ", " << (pair_wins ? "above" : "not above") << " the cutoff " << fmt(d.pair_test_cutoff)
    << " (chi-squared, 1 degree of freedom, at the false-attribution rate)" << (pair_wins ? "." : ": " + best + " alone stands.");
  d.decision.text += w.str();
}

std::optional<ShrinkEstimate> realise_ensemble(const EnsembleLibrary& lib, const EnsembleDiagnosis& d,
                                               const std::vector<Target>& targets, const EnsembleSettings& e,
                                               SimulationRunner& runner, std::ostream& log) {
  const Answer a = d.decision.answer;
  if (e.realise_seeds == 0 || (a != Answer::one_effect && a != Answer::set && a != Answer::pair) || d.decision.set.empty())
    return std::nullopt;
  // The effects realised with their unit magnitudes: the best of an attribution at its mode, or
  // both of a pair at the pair's mode.
  std::vector<std::pair<std::size_t, double>> realised;
  if (a == Answer::pair) {
    if (d.decision.pairs.empty()) return std::nullopt;
    const PairFit& p = *std::find_if(d.decision.pairs.begin(), d.decision.pairs.end(),
                                     [&](const PairFit& x) { return x.a == d.decision.set[0] && x.b == d.decision.set[1]; });
    realised = {{effect_index(lib, p.a), p.u_map}, {effect_index(lib, p.b), p.v_map}};
  } else {
    const std::string& best = d.decision.set.front();
    const auto fit = std::find_if(d.decision.fits.begin(), d.decision.fits.end(), [&](const EffectFit& f) { return f.effect == best; });
    if (fit == d.decision.fits.end()) return std::nullopt;
    realised = {{effect_index(lib, best), fit->u_map}};
  }
  for (const auto& [k, u] : realised)
    if (k >= lib.effects.size()) return std::nullopt;
  std::vector<std::string> keys;
  for (const auto& t : targets) keys.push_back(t.key());
  const auto idx = key_indices(lib, keys);
  const RealisedRuns runs = realised_runs(lib, realised, e.realise_seeds, runner, log, "realised shrink");
  std::vector<Eigen::VectorXd> base_rows, eff_rows;
  for (std::size_t r = 0; r < runs.effect.size(); ++r)
    eff_rows.push_back(runs.effect[r](idx)), base_rows.push_back(runs.baseline[r](idx));
  if (eff_rows.size() < 2) {
    log << "diagnose: realised shrink: fewer than 2 of the " << runs.seeds << " seeds ran; not realised" << std::endl;
    return std::nullopt;
  }
  const Eigen::MatrixXd sigma = lib.noise.covariance(idx, idx);
  EmulatorPrediction full = lib.predict(realised[0].first, realised[0].second);
  if (realised.size() == 2) {
    // The additive pair model of decide().
    const Eigen::MatrixXd c0 = lib.noise.covariance / static_cast<double>(lib.noise.ensemble);
    full = additive_pair([&](double u) { return lib.predict(realised[0].first, u); },
                         [&](double v) { return lib.predict(realised[1].first, v); }, lib.noise.mean, c0)(
        realised[0].second, realised[1].second);
  }
  const EmulatorPrediction pred{full.mean(idx), full.covariance(idx, idx)};
  const auto p = static_cast<Eigen::Index>(idx.size());
  const Eigen::VectorXd y = d.offset.size() == d.y.size() ? Eigen::VectorXd(d.y - d.offset) : d.y;
  return shrink_estimate(y, sigma.diagonal().cwiseSqrt(), lib.noise.mean(idx), sigma / static_cast<double>(lib.noise.ensemble),
                         pred, stack(base_rows, p), stack(eff_rows, p));
}

// ---------------------------------------------------------------------------------------------

std::vector<BlindListCase> read_blind_case_list(const std::string& path, const std::vector<Effect>& effects,
                                                const std::vector<double>& stresses) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the blind case list");
  std::vector<BlindListCase> out;
  std::string line;
  std::size_t no = 0;
  auto words = [](const std::string& s, char sep) {
    std::vector<std::string> w;
    std::string cur;
    for (char c : s + sep)
      if (c == sep || (sep == ' ' && c == '\t')) {
        if (!cur.empty()) w.push_back(cur);
        cur.clear();
      } else if (c != ' ' || sep != ' ') {
        cur += c;
      }
    for (auto& x : w) x = std::string(csv::trim(x));
    return w;
  };
  while (std::getline(in, line)) {
    ++no;
    const std::string body(csv::trim(std::string_view(line).substr(0, line.find('#'))));
    if (body.empty()) continue;
    const std::string where = path + ": line " + std::to_string(no) + ": ";
    const auto f = csv::split_fields(body);
    if (f.size() != 6)
      throw InputError(where + "expected 6 fields 'effect, magnitude, replicate seeds, stresses, noise stress kPa, noise vertical mm', found " +
                       std::to_string(f.size()));
    BlindListCase c;
    c.line = no;
    const std::string eff(csv::trim(f[0])), mag(csv::trim(f[1]));
    if (eff != "none") {
      c.effects = words(eff, '+');
      // Magnitudes "m1+m2": a '+' after an exponent's 'e' (1.2e+09) belongs to the number.
      std::vector<std::string> ms(1);
      for (std::size_t k = 0; k < mag.size(); ++k)
        if (mag[k] == '+' && k > 0 && mag[k - 1] != 'e' && mag[k - 1] != 'E') ms.emplace_back();
        else ms.back() += mag[k];
      for (auto& x : ms) x = std::string(csv::trim(x));
      if (ms.size() != c.effects.size())
        throw InputError(where + std::to_string(c.effects.size()) + " effect(s) but " + std::to_string(ms.size()) + " magnitude(s)");
      if (c.effects.size() > 2) throw InputError(where + "a case holds one effect or a pair, not " + std::to_string(c.effects.size()));
      for (std::size_t k = 0; k < c.effects.size(); ++k) {
        const Effect* e = find_effect(effects, c.effects[k]);
        if (!e) {
          std::string known;
          for (const auto& x : effects) known += (known.empty() ? "" : ", ") + x.name;
          throw InputError(where + "unknown effect '" + c.effects[k] + "'. known: " + known);
        }
        double m;
        if (!csv::parse_double(ms[k], m)) throw InputError(where + "magnitude '" + ms[k] + "' is not a number");
        if (m < e->bound_low || m > e->bound_high)
          throw InputError(where + "magnitude " + fmt(m) + " of " + e->name + " lies outside its physical bounds " +
                           fmt(e->bound_low) + ", " + fmt(e->bound_high));
        if (m < e->prior_low || m > e->prior_high)
          throw InputError(where + "magnitude " + fmt(m) + " of " + e->name + " lies outside its prior " + fmt(e->prior_low) +
                           ", " + fmt(e->prior_high) + " (the emulator covers the prior only)");
        c.magnitudes.push_back(m);
      }
    } else if (mag != "-" && !mag.empty()) {
      throw InputError(where + "a no-effect case takes magnitude '-', got '" + mag + "'");
    }
    for (const auto& s : words(std::string(f[2]), ' ')) {
      if (s.find_first_not_of("0123456789") != std::string::npos)
        throw InputError(where + "replicate seed '" + s + "' is not a non-negative integer");
      c.replicate_seeds.push_back(std::stoull(s));
    }
    if (c.replicate_seeds.size() < 2)
      throw InputError(where + std::to_string(c.replicate_seeds.size()) + " replicate seed(s); a case needs at least 2");
    for (const auto& s : words(std::string(f[3]), ' ')) {
      double v;
      if (!csv::parse_double(s, v)) throw InputError(where + "stress '" + s + "' is not a number");
      if (std::find_if(stresses.begin(), stresses.end(), [&](double x) { return std::abs(x - v) <= 1e-9 * x; }) ==
          stresses.end()) {
        std::string st;
        for (double x : stresses) st += (st.empty() ? "" : ", ") + fmt(x);
        throw InputError(where + "stress " + fmt(v) + " kPa: the baseline ensemble is run at " + st + " kPa only");
      }
      c.stresses_kPa.push_back(v);
    }
    if (c.stresses_kPa.empty()) throw InputError(where + "no stress given");
    if (!csv::parse_double(csv::trim(f[4]), c.noise.stress_kPa) || !csv::parse_double(csv::trim(f[5]), c.noise.vertical_mm) ||
        c.noise.stress_kPa < 0 || c.noise.vertical_mm < 0)
      throw InputError(where + "noise '" + std::string(csv::trim(f[4])) + "', '" + std::string(csv::trim(f[5])) +
                       "' must be two numbers >= 0 (kPa, mm)");
    out.push_back(c);
  }
  if (out.empty()) throw InputError(path + ": no cases");
  return out;
}

std::vector<BlindListCase> draw_blind_list(const std::vector<Effect>& effects, std::size_t cases, std::size_t replicates,
                                           std::uint64_t first_replicate_seed, std::uint64_t rng_seed,
                                           const std::vector<double>& stresses, const MeasurementNoise& noise) {
  std::mt19937_64 rng(rng_seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t n = cases ? cases : effects.size() + 1;
  std::vector<BlindListCase> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = i % (effects.size() + 1);
    const double draw = u(rng);
    if (k < effects.size()) out[i].effects = {effects[k].name}, out[i].magnitudes = {effects[k].from_unit(draw)};
    for (std::size_t r = 0; r < replicates; ++r) out[i].replicate_seeds.push_back(first_replicate_seed + i * replicates + r);
    out[i].stresses_kPa = stresses;
    out[i].noise = noise;
  }
  return out;
}

EnsembleBlindScores run_blind_ensemble(std::vector<EnsembleBlindCase>& cases, const EnsembleLibrary& lib,
                                       const std::vector<Effect>& effects, const FeatureSettings& feat,
                                       const EnsembleSettings& e, SimulationRunner& runner, const std::string& folder,
                                       std::ostream& log) {
  fs::create_directories(folder);
  std::vector<RunSpec> lab;
  for (const auto& c : cases)
    for (std::uint64_t seed : c.truth.replicate_seeds)
      for (double st : c.truth.stresses_kPa) {
        std::vector<std::pair<const Effect*, double>> hidden;
        for (std::size_t k = 0; k < c.truth.effects.size(); ++k)
          hidden.emplace_back(find_effect(effects, c.truth.effects[k]), c.truth.magnitudes[k]);
        lab.push_back(combined_run(hidden, st, seed));
      }
  log << "blind: " << cases.size() << " cases, " << lab.size() << " synthetic lab runs" << std::endl;
  const auto curves = runner.run(lab);
  EnsembleBlindScores sc;
  std::size_t at = 0;
  std::ofstream csvf(folder + "/blind_cases.csv");
  csvf << "case,hidden,magnitude,stresses_kPa,replicates,detectable,largest_shift_replicate_sd,answer,named,best,"
          "interval_low,interval_high,right,predicted_shrink_sd,predicted_shrink_se,realised_shrink_sd,realised_shrink_se,top2\n";
  for (std::size_t i = 0; i < cases.size(); ++i) {
    EnsembleBlindCase& c = cases[i];
    char name[32];
    std::snprintf(name, sizeof name, "/case_%02zu", i + 1);
    const std::string dir = folder + name;
    fs::create_directories(dir);
    std::mt19937_64 rng(1000003 * (i + 1) + c.truth.replicate_seeds.front());
    std::normal_distribution<double> g(0.0, 1.0);
    std::vector<std::string> files;
    std::vector<double> declared;
    for (std::size_t r = 0; r < c.truth.replicate_seeds.size(); ++r)
      for (double st : c.truth.stresses_kPa) {
        const auto& cv = curves[at++];
        if (!cv) continue;
        const std::string f = dir + "/lab_" + std::to_string(r + 1) + "_" + fmt(st, 4) + "kPa.csv";
        std::ofstream o(f);
        const bool tilt = e.tilt && cv->cap_tilt_rad.size() == cv->displacement_mm.size();
        o << "shear_displacement_mm,shear_stress_kPa,vertical_displacement_mm,normal_stress_kPa"
          << (tilt ? std::string(",") + kTiltColumn : std::string()) << "\n";
        for (std::size_t k = 0; k < cv->displacement_mm.size(); ++k) {
          o << value_text(cv->displacement_mm[k]) << "," << value_text(cv->shear_stress_kPa[k] + c.truth.noise.stress_kPa * g(rng))
            << "," << value_text(cv->vertical_mm[k] + c.truth.noise.vertical_mm * g(rng)) << "," << value_text(st);
          if (tilt) o << "," << value_text(cv->cap_tilt_rad[k] + c.truth.noise.tilt_rad * g(rng));
          o << "\n";
        }
        files.push_back(f);
        declared.push_back(st);
      }
    // Detectability of the truth: the emulated, seed-averaged shift (pairs: the sum of the two
    // shifts) in replicate sd, over the observables the case provides.
    std::vector<std::string> keys;
    for (const auto& k : lib.keys)
      for (double st : c.truth.stresses_kPa)
        if (k.size() > 7 && k.find(" @ " + fmt(st, 4) + " kPa") != std::string::npos) keys.push_back(k);
    const auto idx = key_indices(lib, keys);
    Eigen::VectorXd shift = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(idx.size()));
    for (std::size_t k = 0; k < c.truth.effects.size(); ++k) {
      const std::size_t j = effect_index(lib, c.truth.effects[k]);
      const Effect* ef = lib.effects[j];
      shift += lib.predict(j, ef->to_unit(c.truth.magnitudes[k])).mean(idx) - lib.noise.mean(idx);
    }
    c.shift_sd = c.truth.effects.empty() ? 0.0 : shift.cwiseAbs().cwiseQuotient(lib.noise.sd()(idx)).maxCoeff();
    c.detectable = c.shift_sd > 2.0;
    try {
      const auto groups = read_lab_groups(files, declared);
      auto targets = targets_from_curves(groups, feat, c.truth.noise);
      const auto pcs = pc_targets(lib, groups);
      targets.insert(targets.end(), pcs.begin(), pcs.end());
      EnsembleDiagnosis d = diagnose_ensemble(lib, targets, e);
      realised_pair_test(lib, targets, e, d, runner, log);
      c.shrink = realise_ensemble(lib, d, targets, e, runner, log);
      c.answer = d.decision.answer;
      c.set = d.decision.set;
      c.best = d.decision.fits.empty() ? "" : d.decision.fits.front().effect;
      // The two best: a pair answer's two effects, else the best surviving effect and its best
      // partner, else the two best single effects by evidence.
      if (d.decision.answer == Answer::pair) c.top2 = d.decision.set;
      else if (!d.decision.partner.empty() && !d.decision.set.empty()) c.top2 = {d.decision.set.front(), d.decision.partner};
      for (std::size_t k = 0; k < d.decision.fits.size() && c.top2.size() < 2; ++k) c.top2.push_back(d.decision.fits[k].effect);
      c.text = d.decision.text;
      if (c.truth.effects.size() == 1) {
        const Effect* ef = find_effect(effects, c.truth.effects[0]);
        c.u_true = ef->to_unit(c.truth.magnitudes[0]);
        for (const auto& f : d.decision.fits)
          if (f.effect == c.truth.effects[0]) c.u_low = f.u_low, c.u_high = f.u_high;
      }
    } catch (const InputError& err) {
      c.text = std::string("not diagnosed: ") + err.what();
      log << "blind: case " << i + 1 << ": " << err.what() << std::endl;
      continue;
    }
    const bool attributed = c.answer == Answer::one_effect || c.answer == Answer::set || c.answer == Answer::pair;
    const bool quiet = c.answer == Answer::no_effect_needed || c.answer == Answer::not_detectable;
    auto named = [&](const std::string& n) { return std::find(c.set.begin(), c.set.end(), n) != c.set.end(); };
    if (c.truth.effects.empty()) {
      ++sc.none;
      sc.false_attributions += attributed;
      c.right = !attributed;
    } else if (c.truth.effects.size() == 2) {
      ++sc.pairs;
      // Both members in the top 2 of the evidence ranking (issue 13), whatever the verdict.
      auto top = [&](const std::string& n) { return std::find(c.top2.begin(), c.top2.end(), n) != c.top2.end(); };
      c.right = top(c.truth.effects[0]) && top(c.truth.effects[1]);
      sc.pairs_right += c.right;
    } else {
      // A pair answer names a second effect that is not there: not a hit.
      const bool hit = attributed && c.answer != Answer::pair && named(c.truth.effects[0]);
      c.right = c.detectable ? hit : (quiet || (c.answer == Answer::one_effect && hit));
      if (c.detectable) ++sc.detectable, sc.detectable_right += c.right;
      else ++sc.undetectable, sc.undetectable_right += c.right;
      if (hit) {
        ++sc.intervals;
        c.covered = c.u_low <= c.u_true && c.u_true <= c.u_high;
        sc.covered += c.covered;
      }
    }
    if (attributed && c.shrink && c.shrink->predicted > 2.0 * c.shrink->predicted_se) {
      ++sc.shrink_checked;
      sc.shrink_within += std::abs(c.shrink->realised - c.shrink->predicted) <= kShrinkTolerance * std::abs(c.shrink->predicted);
    }
    std::string hidden, mags, st;
    for (std::size_t k = 0; k < c.truth.effects.size(); ++k)
      hidden += (k ? "+" : "") + c.truth.effects[k], mags += (k ? "+" : "") + value_text(c.truth.magnitudes[k]);
    for (double s : c.truth.stresses_kPa) st += (st.empty() ? "" : " ") + fmt(s, 4);
    const std::string setn = joined(c.set);
    csvf << i + 1 << "," << (hidden.empty() ? "none" : hidden) << "," << mags << "," << st << ","
         << c.truth.replicate_seeds.size() << "," << c.detectable << "," << value_text(c.shift_sd) << ","
         << answer_name(c.answer) << "," << setn << "," << c.best << "," << value_text(c.u_low) << ","
         << value_text(c.u_high) << "," << c.right;
    if (c.shrink)
      csvf << "," << value_text(c.shrink->predicted) << "," << value_text(c.shrink->predicted_se) << ","
           << value_text(c.shrink->realised) << "," << value_text(c.shrink->realised_se);
    else
      csvf << ",,,,";
    csvf << "," << joined(c.top2) << "\n";  // the two best that a pair case is scored on
    log << "blind: case " << i + 1 << "/" << cases.size() << ": hidden " << (hidden.empty() ? "none" : hidden) << " ("
        << (c.detectable ? "detectable" : "below detectability") << ", " << fmt(c.shift_sd) << " sd), answer "
        << answer_name(c.answer) << (setn.empty() ? "" : " [" + setn + "]") << std::endl
        << "blind: case " << i + 1 << " verdict: " << c.text << std::endl;
  }
  return sc;
}

std::string ensemble_blind_markdown(const std::vector<EnsembleBlindCase>& cases, const EnsembleBlindScores& s) {
  std::ostringstream o;
  o << "| case | hidden | magnitude | stresses (kPa) | largest shift (replicate sd) | detectable | answer | named | "
       "90 % interval (prior scale) | right | shrink predicted | shrink realised |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& c = cases[i];
    std::string hidden, mags, st;
    for (std::size_t k = 0; k < c.truth.effects.size(); ++k)
      hidden += (k ? "+" : "") + c.truth.effects[k], mags += (k ? "+" : "") + fmt(c.truth.magnitudes[k]);
    for (double x : c.truth.stresses_kPa) st += (st.empty() ? "" : " ") + fmt(x, 4);
    const std::string setn = joined(c.set, ", ");
    o << "| " << i + 1 << " | " << (hidden.empty() ? "none" : hidden) << " | " << (mags.empty() ? "-" : mags) << " | " << st
      << " | " << fmt(c.shift_sd) << " | " << (c.truth.effects.empty() ? "-" : (c.detectable ? "yes" : "no")) << " | "
      << answer_name(c.answer) << " | " << (setn.empty() ? "-" : setn) << " | "
      << (c.truth.effects.size() == 1 ? fmt(c.u_low, 2) + " - " + fmt(c.u_high, 2) + " (true " + fmt(c.u_true, 2) + ")" : "-")
      << " | " << (c.right ? "yes" : "no") << " | "
      << (c.shrink ? fmt(c.shrink->predicted) + " +- " + fmt(c.shrink->predicted_se, 2) : std::string("-")) << " | "
      << (c.shrink ? fmt(c.shrink->realised) + " +- " + fmt(c.shrink->realised_se, 2) : std::string("-")) << " |\n";
  }
  auto rate = [](std::size_t a, std::size_t b) { return std::to_string(a) + " / " + std::to_string(b); };
  o << "\ndetectable single-effect cases named (alone or in a collinear set): " << rate(s.detectable_right, s.detectable)
    << " (target >= 90 %)\n"
    << "below-detectability cases answered none, not detectable or the truth: " << rate(s.undetectable_right, s.undetectable)
    << "\n"
    << "pairs with both members in the top 2 by evidence: " << rate(s.pairs_right, s.pairs) << " (target >= 70 %)\n"
    << "false attributions on no-effect cases: " << rate(s.false_attributions, s.none) << " (target <= 5 %)\n"
    << "true magnitude inside the 90 % interval, cases naming the truth: " << rate(s.covered, s.intervals)
    << " (target >= 80 %)\n"
    << "realised shrink within +-15 % of the predicted, attributions predicting more than 2 standard errors: "
    << rate(s.shrink_within, s.shrink_checked) << " (target >= 80 %)\n";
  return o.str();
}

double void_ratio_shift_at(const EnsembleLibrary& lib, std::size_t k, double u) {
  if (k >= lib.void_ratio_reached.size() || lib.void_ratio_reached[k].empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto& v = lib.void_ratio_reached[k];
  if (u <= v.front().u) return v.front().mean_shift;
  for (std::size_t i = 1; i < v.size(); ++i)
    if (u <= v[i].u) {
      const double w = (u - v[i - 1].u) / (v[i].u - v[i - 1].u);
      return (1.0 - w) * v[i - 1].mean_shift + w * v[i].mean_shift;
    }
  return v.back().mean_shift;
}

std::string void_ratio_markdown(const EnsembleLibrary& lib) {
  std::ostringstream o;
  o << "Baseline void ratio at the start of the shear (noise seeds):";
  bool any = false;
  for (std::size_t j = 0; j < lib.baseline_void_ratio.size(); ++j)
    if (std::isfinite(lib.baseline_void_ratio[j]))
      o << (any ? "," : "") << " " << fmt(lib.baseline_void_ratio[j], 4) << " (sd " << fmt(lib.baseline_void_ratio_sd[j], 2)
        << ") at " << fmt(lib.normal_stresses_kPa[j], 4) << " kPa",
          any = true;
  if (!any) return "No run recorded its void ratio.\n";
  o << ".\n\n| effect | magnitude | void ratio shift (mean over the runs) | sd | runs |\n|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < lib.effects.size() && k < lib.void_ratio_reached.size(); ++k) {
    const Effect* e = lib.effects[k];
    if (!e->preparation) continue;  // shear-stage effects shear the baseline's specimens
    for (const auto& v : lib.void_ratio_reached[k])
      o << "| " << e->name << " | " << e->format(e->from_unit(v.u)) << " | " << fmt(v.mean_shift, 2) << " | "
        << fmt(v.sd, 2) << " | " << v.runs << " |\n";
  }
  return o.str();
}

std::string detectability_markdown(const EnsembleLibrary& lib) {
  std::ostringstream o;
  o << "| effect | prior | weakest at | detectable (2 replicate sd) | observable |\n|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < lib.effects.size(); ++k) {
    const Effect* e = lib.effects[k];
    const Detectability& d = lib.detectability[k];
    std::string where, obs;
    if (d.below) where = "at or below " + e->format(e->from_unit(*d.below)), obs = d.observable_below;
    if (d.above)
      where += (where.empty() ? "" : "; ") + std::string("at or above ") + e->format(e->from_unit(*d.above)),
          obs += (obs.empty() ? "" : "; ") + d.observable_above;
    o << "| " << e->name << " | " << e->prior_text() << " | "
      << e->format(e->from_unit(d.weakest)) << " | " << (where.empty() ? "not within the prior" : where) << " | "
      << (obs.empty() ? "-" : obs) << " |\n";
  }
  return o.str();
}

}  // namespace analysis
