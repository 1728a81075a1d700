// `rotorbench log convert`: an outside log (any CSV, headerless or not, plus an optional second
// file joined on time) through a mapping file into Log CSV v1 (SI, NED world, FRD body). Prints
// the channels found, rows, duration, rate and the time offsets between inputs and outputs.
#include "cmd_log.hpp"

#include <cstdio>

#include "rotorbench/log_import.hpp"
#include "rotorbench/vehicle_io.hpp"

namespace rbapp {
namespace {

struct LogArgs {
  CLI::App* cmd = nullptr;
  CLI::App* convert = nullptr;
  std::string file, mapping, out, vehicle;
  double max_lag_s = 0.2;
};

LogArgs g_log;  // CLI11 binds to addresses that outlive parsing

// "w1, w2, w3, w4" -> "w1..w4" for families of consecutive motor channels.
std::string channelList(const std::vector<std::string>& cols) {
  std::string s;
  for (std::size_t i = 0; i < cols.size();) {
    std::size_t j = i;
    const std::string& c = cols[i];
    const bool numbered = c.size() >= 2 && c.back() >= '1' && c.back() <= '8';
    const std::string stem = numbered ? c.substr(0, c.size() - 1) : c;
    while (numbered && j + 1 < cols.size() && cols[j + 1].size() == c.size() &&
           cols[j + 1].compare(0, stem.size(), stem) == 0 && cols[j + 1].back() == cols[j].back() + 1)
      ++j;
    s += (s.empty() ? "" : ", ") + (j > i ? c + ".." + cols[j] : c);
    i = j + 1;
  }
  return s;
}

}  // namespace

void addLogCommand(CLI::App& app) {
  LogArgs* a = &g_log;
  a->cmd = app.add_subcommand("log", "outside flight logs: convert to Log CSV v1 through a mapping file");
  a->cmd->require_subcommand(1);
  a->convert = a->cmd->add_subcommand("convert", "import FILE through --mapping and write Log CSV v1");
  a->convert->add_option("file", a->file, "the log (CSV, with or without header)")->required();
  a->convert
      ->add_option("--mapping", a->mapping, "mapping file or name under presets/logs (thesis_doublets, crazyflie)")
      ->required();
  a->convert->add_option("--out", a->out, "Log CSV v1 file to write");
  a->convert->add_option("--vehicle", a->vehicle,
                         "vehicle preset for the torque-proxy time offsets (default: the mapping's)");
  a->convert->add_option("--max-lag-s", a->max_lag_s, "largest time offset searched [s]")->capture_default_str();
}

bool logParsed() { return g_log.cmd && g_log.cmd->parsed(); }

int cmdLog() {
  const LogArgs& a = g_log;
  const rb::ImportedLog im = rb::importLog(a.file, a.mapping);
  const rb::LogData& d = im.log;
  const rb::LogTiming tm = rb::logTiming(d);
  const std::string vname = a.vehicle.empty() ? im.vehicle : a.vehicle;
  std::printf("log       %s\nmapping   %s%s%s\n", a.file.c_str(), im.mapping.c_str(), vname.empty() ? "" : ", vehicle ",
              vname.c_str());
  std::printf("rows      %zu of %zu (%zu leading dropped), %.3f s, %.2f Hz (median interval %.4g ms)\n", tm.rows,
              im.source_rows, im.dropped_rows, tm.duration_s, tm.rate_Hz, tm.median_dt_s * 1e3);
  std::printf("channels  %s\n", channelList(d.columns).c_str());
  if (!d.ignored_columns.empty()) {
    std::string s;
    for (const std::string& c : d.ignored_columns) s += (s.empty() ? "" : ", ") + c;
    std::printf("unmapped  %s\n", s.c_str());
  }
  for (const std::string& n : im.notes) std::printf("note      %s\n", n.c_str());

  std::vector<Eigen::Vector3d> r_B;  // rotor positions for the torque-proxy offsets
  if (!vname.empty()) {
    const rb::Vehicle v = rb::loadVehicle(vname);
    for (int i = 0; i < v.n_rotors; ++i) r_B.push_back(v.rotors[static_cast<std::size_t>(i)].r_B_m);
  }
  const std::vector<rb::TimeOffset> offs = rb::estimateTimeOffsets(d, r_B, a.max_lag_s);
  if (offs.empty()) std::printf("offset    none estimated (no input/speed or speed/rate channel pair)\n");
  for (const rb::TimeOffset& o : offs)
    std::printf("offset    %s -> %s: %+.4f s, correlation %.3f (%.3f at 0 s)%s\n", o.input.c_str(), o.output.c_str(),
                o.lag_s, o.correlation, o.correlation_at_zero, o.at_search_limit ? ", at the search limit" : "");
  if (!a.out.empty()) {
    rb::writeLogData(d, a.out);
    std::printf("wrote     %s\n", a.out.c_str());
  }
  return 0;
}

}  // namespace rbapp
