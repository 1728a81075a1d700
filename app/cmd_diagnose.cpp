// `rotorbench diagnose`: where the model departs from real logs, which candidate effect causes
// it, and how far the gap shrinks on held-out data; `rotorbench diagnose-bench`: the same on
// synthetic logs with a hidden effect per case, scored.
#include "cmd_diagnose.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "rotorbench/diagnose/diagnose.hpp"
#include "rotorbench/diagnose/report.hpp"
#include "rotorbench/verify/diagnose_bench.hpp"
#include "rotorbench/verify/independent_bench.hpp"
#include "rotorbench/verify/real_flights.hpp"

namespace rbapp {
namespace {

struct Args {
  CLI::App *diagnose = nullptr, *bench = nullptr, *validate = nullptr;
  rb::diag::DiagnoseOptions o;
  std::string report, json;
  rb::diag::BenchOptions b;
  bool b_markdown = false;
  rb::verify::IndependentOptions v;
  std::string v_set = "tuning";
  bool v_sensitivity = false;
  std::string v_real;  // a data root: the real flights instead of the generated ones
};
Args g;  // CLI11 binds to addresses that outlive parsing

void printGap(const rb::diag::ChannelGap& c, bool after) {
  const rb::diag::GapMetrics& m = after ? c.after : c.before;
  std::printf("  %-6s %-8s rmse %10.4g  nrmse %6.3f  fit %6.1f %%  U %5.3f (bias %.2f var %.2f cov %.2f)  zero %9.4g  mean %9.4g  noise %9.4g\n",
              c.channel.name().c_str(), c.channel.unit(), m.rmse, m.nrmse, m.fit_pct, m.theil_u, m.theil_bias, m.theil_variance,
              m.theil_covariance, m.rmse_zero, m.rmse_mean, m.noise_floor);
}

int runDiagnose() {
  const auto t0 = std::chrono::steady_clock::now();
  g.o.progress = [t0](const std::string& s) {
    std::printf("[%6.2f s] %s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), s.c_str());
    std::fflush(stdout);
  };
  const rb::diag::DiagnosisResult r = rb::diag::diagnose(g.o);
  std::printf("\nsplit: %s\nmethod: %s\n\nwhere: held-out gap of the nominal model (nrmse = rmse / std of the measured signal)\n",
              r.split.c_str(), r.method.c_str());
  for (const rb::diag::ChannelGap& c : r.nominal) printGap(c, false);
  std::printf("  dominant channel: %s\n  worst windows:", r.dominantName().c_str());
  for (const rb::diag::SliceGap& s : r.worst_windows) std::printf("  %s (rmse %.3g)", s.label.c_str(), s.rmse);
  std::printf("\n\nwhich: candidates, best first (share of the held-out gap above the noise floor closed, all\n"
              "channels; RMSE change of the dominant channel)\n");
  for (const std::string& line : rb::diag::rankedCandidatesText(r.ranked, "  ")) std::printf("%s\n", line.c_str());
  std::printf("\nhow far (held-out, with %s):\n", r.combination.empty() ? "no addition" : "the combination");
  for (const rb::diag::ChannelGap& c : r.combined)
    std::printf("  %-6s rmse %10.4g -> %10.4g  (%s of the gap above the noise floor closed)\n", c.channel.name().c_str(),
                c.before.rmse, c.after.rmse, std::isfinite(c.closed_pct) ? (std::to_string(std::lround(c.closed_pct)) + " %").c_str() : "n/a");
  std::printf("\nanswer: %s\n(%.2f s)\n", r.summary.c_str(), r.seconds);
  if (!g.report.empty() || !g.json.empty()) {
    rb::diag::writeReport(r, g.report, g.json);
    if (!g.report.empty()) std::printf("report: %s\n", g.report.c_str());
    if (!g.json.empty()) std::printf("json: %s\n", g.json.c_str());
  }
  return 0;
}

int runBench() {
  g.b.progress = [](const std::string& s) {
    std::fprintf(g.b_markdown ? stderr : stdout, "%s\n", s.c_str());
    std::fflush(stdout);
  };
  const auto t0 = std::chrono::steady_clock::now();
  const rb::diag::BenchResult r = rb::diag::runDiagnoseBench(g.b);
  // The docs' table: the result as it is, whatever the score (the terminal run is the check).
  if (g.b_markdown) {
    std::printf("%s", r.markdown().c_str());
    return 0;
  }
  std::printf("\n%s(%.1f s)\n", r.table().c_str(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  const bool pass = r.top1_pct >= 90.0 && r.median_shrink_pct >= 70.0 && r.false_positives == 0 && r.outside_unexplained;
  return pass ? 0 : 1;
}

// The independent bench's targets (verify/independent_bench.hpp) on one set.
bool targetsMet(const rb::verify::SetScore& s) {
  return s.top1_pct() >= 95.0 && s.false_positives == 0 && s.none_cases >= 6 &&
         s.outside_unexplained >= 0.9 * s.outside_cases && s.median_shrink_pct >= 80.0;
}

// --sensitivity: the tuning set again with each threshold at half and at one and a half times
// its value, one line per run.
void sensitivity() {
  struct Knob {
    const char* name;
    double rb::diag::Thresholds::*field;
  };
  const Knob knobs[] = {{"above_noise", &rb::diag::Thresholds::above_noise},
                        {"sigmas", &rb::diag::Thresholds::sigmas},
                        {"supported_share", &rb::diag::Thresholds::supported_share},
                        {"harm", &rb::diag::Thresholds::harm},
                        {"min_effect_pct", &rb::diag::Thresholds::min_effect_pct},
                        {"min_speed_pct", &rb::diag::Thresholds::min_speed_pct}};
  std::printf("\nthreshold sensitivity (tuning set):\n");
  for (const Knob& k : knobs)
    for (const double f : {0.5, 1.5}) {
      rb::verify::IndependentOptions o = g.v;
      o.sets = {rb::verify::CaseSet::Tuning};
      o.progress = nullptr;
      o.diagnose.thresholds.*k.field *= f;
      const rb::verify::IndependentResult r = rb::verify::runIndependentBench(o);
      const rb::verify::SetScore& s = r.scores.front();
      std::printf("  %-16s x%.1f = %-7.3g top-1 %3.0f %%  false positives %d/%d  outside unexplained %d/%d  median shrink %3.0f %%\n",
                  k.name, f, o.diagnose.thresholds.*k.field, s.top1_pct(), s.false_positives, s.none_cases,
                  s.outside_unexplained, s.outside_cases, s.median_shrink_pct);
      std::fflush(stdout);
    }
}

// --real DIR: the real flights' pairs as one Markdown table (progress on stderr).
int runReal() {
  const std::vector<rb::verify::RealPairResult> r = rb::verify::runRealPairs(g.v_real, [](const std::string& s) {
    std::fprintf(stderr, "%s\n", s.c_str());
  });
  std::printf("%s", rb::verify::realPairsMarkdown(r).c_str());
  return 0;
}

int runValidate() {
  if (!g.v_real.empty()) return runReal();
  // CLI11 has checked the set's name.
  if (g.v_set == "tuning") g.v.sets = {rb::verify::CaseSet::Tuning};
  if (g.v_set == "holdout") g.v.sets = {rb::verify::CaseSet::Holdout};
  if (g.v_set == "all") g.v.sets = {rb::verify::CaseSet::Tuning, rb::verify::CaseSet::Holdout};
  const auto t0 = std::chrono::steady_clock::now();
  g.v.progress = [t0](const std::string& s) {
    std::printf("[%7.1f s] %s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), s.c_str());
    std::fflush(stdout);
  };
  const rb::verify::IndependentResult r = rb::verify::runIndependentBench(g.v);
  std::printf("\n%s(%.1f s)\n", r.table().c_str(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  if (g.v_sensitivity) sensitivity();
  bool pass = g.v.only.empty();
  for (const rb::verify::SetScore& s : r.scores) pass = pass && targetsMet(s);
  return pass ? 0 : 1;
}

}  // namespace

void addDiagnoseCommands(CLI::App& app) {
  g.diagnose = app.add_subcommand("diagnose", "sim-to-real gap: where, which effect, how far it shrinks on held-out data");
  g.diagnose->add_option("--vehicle", g.o.vehicle, "nominal vehicle preset")->required();
  g.diagnose->add_option("--fragment", g.o.fragments, "merge a preset fragment over the vehicle (repeatable)");
  g.diagnose->add_option("--log", g.o.logs, "training log (repeatable)")->required();
  g.diagnose->add_option("--holdout", g.o.holdout, "held-out log (repeatable); without: --split by time");
  g.diagnose->add_option("--split", g.o.split, "share of each log that trains when no --holdout")->capture_default_str();
  g.diagnose->add_option("--mapping", g.o.mapping, "read the logs through this mapping (presets/logs/NAME or a file)");
  g.diagnose->add_option("--window", g.o.window_s, "output-error window [s]")->capture_default_str();
  g.diagnose->add_option("--smoothing", g.o.smoothing_s, "differentiation window [s]")->capture_default_str();
  g.diagnose->add_option("--report", g.report, "write the self-contained HTML report here");
  g.diagnose->add_option("--json", g.json, "write the JSON result here (schema in the README)");
  g.bench = app.add_subcommand("diagnose-bench", "regression check: the diagnosis on logs the engine itself flies (not a validation)");
  g.bench->add_option("--vehicle", g.b.vehicle, "vehicle preset")->capture_default_str();
  g.bench->add_option("--seed", g.b.seed, "random seed")->capture_default_str();
  g.bench->add_flag("--small", g.b.small, "the CI subset of cases");
  g.bench->add_option("--case", g.b.only, "run only cases whose names contain this (repeatable)");
  g.bench->add_option("--write-logs", g.b.write_logs, "write each case's synthetic logs into this folder (Log CSV v1)");
  g.bench->add_flag("--verbose", g.b.verbose, "list every candidate's verdict per case");
  g.bench->add_flag("--markdown", g.b_markdown, "print the results as a Markdown table without wall times (exit 0)");
  g.validate = app.add_subcommand("validate-diagnosis",
                                  "validate the diagnosis on flights of the independent truth generator (frozen cases)");
  g.validate->add_option("--set", g.v_set, "tuning, holdout or all")
      ->capture_default_str()
      ->check(CLI::IsMember({"tuning", "holdout", "all"}));
  g.validate->add_option("--case", g.v.only, "run only cases whose id contains this (repeatable)");
  g.validate->add_option("--duration", g.v.duration_s, "seconds per flight")->capture_default_str();
  g.validate->add_option("--write-logs", g.v.write_logs, "write each case's flights into this folder (Log CSV v1)");
  g.validate->add_flag("--sensitivity", g.v_sensitivity, "rerun the tuning set with each threshold x0.5 and x1.5");
  g.validate->add_flag("--verbose", g.v.verbose, "list every candidate's verdict per case");
  g.validate->add_option("--real", g.v_real,
                         "instead: the real flights under this data folder, trained on one flight and held out on another "
                         "of the same campaign (a Markdown table)");
}

bool diagnoseParsed() {
  return (g.diagnose && g.diagnose->parsed()) || (g.bench && g.bench->parsed()) || (g.validate && g.validate->parsed());
}

int cmdDiagnose() { return g.validate->parsed() ? runValidate() : g.bench->parsed() ? runBench() : runDiagnose(); }

}  // namespace rbapp
