// Import of outside logs through a mapping file (io/log_import.hpp, presets/logs/README.md).
// This file: the frame conversions, the source files read and converted as the mapping says
// (log_import_mapping.cpp), the join, and importLog / logTiming / writeLogData; the time-offset
// estimates are in log_import_offsets.cpp.
#include "rotorbench/io/log_import.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "log_import_internal.hpp"
#include "rotorbench/io/input_error.hpp"
#include "rotorbench/io/table_csv.hpp"
#include "rotorbench/io/vehicle_file.hpp"

namespace rb {

using detail::baseRank;
using detail::ChannelName;
using detail::ChannelSpec;
using detail::Mapping;
using detail::parseChannel;
using detail::readMapping;
using detail::SourceSpec;

Eigen::Matrix3d worldToNed(WorldFrame f) {
  Eigen::Matrix3d R;
  switch (f) {
    case WorldFrame::NED: R.setIdentity(); break;
    // N = y_ENU, E = x_ENU, D = -z_ENU (a half turn about (1,1,0)/sqrt2).
    case WorldFrame::ENU: R << 0, 1, 0, 1, 0, 0, 0, 0, -1; break;
    // N = x, E = -y, D = -z (a half turn about x).
    case WorldFrame::NWU: R = Eigen::Vector3d(1, -1, -1).asDiagonal(); break;
  }
  return R;
}

Eigen::Matrix3d bodyToFrd(BodyFrame f) {
  // FLU -> FRD: forward stays, right = -left, down = -up (a half turn about x).
  return f == BodyFrame::FRD ? Eigen::Matrix3d::Identity() : Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal());
}

Quat4 attitudeToNedFrd(const Quat4& q_src, WorldFrame w, BodyFrame b) {
  // R_WB = R_{NED,w} R_src R_{b,FRD}; R_{b,FRD} = bodyToFrd(b)^T.
  const Quat4 q_Nw = rotationToQuat(worldToNed(w));
  const Quat4 q_bF = rotationToQuat(bodyToFrd(b).transpose());
  return quatMultiply(quatMultiply(q_Nw, q_src), q_bF);
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---------------------------------------------------------------- reading a source file

std::string readText(const std::string& path) {
  checkFileSize(path, kMaxLogFileBytes, "a log");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, 0, "", "cannot open file");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

NumericTable readSource(const std::string& path, bool header) {
  CsvReadOptions o;
  o.min_rows = 2;
  o.max_bytes = kMaxLogFileBytes;
  o.max_bytes_what = "a log";
  if (header) return readNumericCsv(path, o);
  // Headerless: name the columns "column K" after the cell count of the first data line.
  const std::string text = readText(path);
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t a = line.find_first_not_of(" \t\r");
    if (a == std::string::npos || line[a] == '#') continue;
    // The delimiter is the most frequent of , ; tab (as readNumericCsv detects it).
    std::size_t best = 0;
    for (const char c : {',', ';', '\t'})
      best = std::max(best, static_cast<std::size_t>(std::count(line.begin(), line.end(), c)));
    for (std::size_t k = 1; k <= best + 1; ++k) o.headerless_names.push_back("column " + std::to_string(k));
    break;
  }
  if (o.headerless_names.empty()) throw InputError(path, 0, "", "empty file (no data)");
  return readNumericCsvString(text, path, o);
}

int columnOf(const NumericTable& t, const ChannelSpec& c, const Mapping& m, const SourceSpec& s) {
  const std::string where = "for " + s.section + "." + c.key + " (" + m.file + ":" + std::to_string(c.line) + ")";
  if (c.index > 0) {
    if (c.index > static_cast<int>(t.columns.size()))
      throw InputError(t.file, t.lines.empty() ? 0 : t.lines.front(), "column " + std::to_string(c.index),
                       "no such column " + where + ": the file has " + std::to_string(t.columns.size()));
    return c.index - 1;
  }
  const int i = t.find(c.column);
  if (i < 0)
    throw InputError(t.file, t.header_line, c.column, "no such column " + where + " (have: " + t.columnList() + ")");
  return i;
}

// The SI values of one channel over rows [from, end); a NaN or empty cell is an error.
std::vector<double> convertColumn(const NumericTable& t, int col, std::size_t from, const ChannelSpec& c) {
  const NumericColumn& nc = t.columns[static_cast<std::size_t>(col)];
  std::vector<double> v;
  v.reserve(t.rows() - from);
  for (std::size_t k = from; k < t.rows(); ++k) {
    const double raw = nc.values[k];
    if (!std::isfinite(raw)) {
      const bool bad = nc.first_bad_line == t.lines[k];
      throw InputError(
          t.file, t.lines[k], nc.name,
          (bad ? "not a finite number: '" + nc.first_bad_text + "'" : std::string("empty or not a number")) +
              " (channel " + c.name.str() + ")");
    }
    v.push_back((raw * c.scale + c.offset) * c.unit.a + c.unit.b);
    if (const std::string why = implausibleValue(c.name.str(), v.back()); !why.empty()) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.6g", v.back());
      throw InputError(t.file, t.lines[k], nc.name,
                       std::string(buf) + " after the mapping's unit, scale and offset (channel " + c.name.str() + ") is " +
                           why);
    }
  }
  return v;
}

void requireIncreasing(const NumericTable& t, int col, std::size_t from, const std::vector<double>& time) {
  for (std::size_t k = 1; k < time.size(); ++k)
    if (!(time[k] > time[k - 1])) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "time not increasing (%.9g s after %.9g s)", time[k], time[k - 1]);
      throw InputError(t.file, t.lines[from + k], t.columns[static_cast<std::size_t>(col)].name, buf);
    }
}

using Columns = std::map<std::string, std::vector<double>>;

struct Source {
  NumericTable table;
  std::size_t from = 0;   // first kept data row
  std::vector<double> t;  // SI seconds, kept rows
  Columns cols;           // converted channels except t, kept rows
};

// Rotate the vector and quaternion groups of one source into NED/FRD. Returns what was done.
std::string convertFrames(const SourceSpec& s, const std::string& file, Source* src) {
  Columns* cols = &src->cols;
  const char* world_name[] = {"NED", "ENU", "NWU"};
  std::set<std::string> tags;
  for (const ChannelSpec& c : s.channels) tags.insert(c.name.tag);
  std::vector<std::string> done;
  for (const std::string& tag : tags) {
    const auto name = [&](const std::string& b) { return tag.empty() ? b : b + "_" + tag; };
    const auto has = [&](const std::string& b) { return cols->count(name(b)) != 0; };
    // A group is all or nothing; the error names the first mapped member's mapping line.
    const auto requireAll = [&](const std::vector<std::string>& group, const std::string& why) {
      const auto have = std::find_if(group.begin(), group.end(), has);
      const auto miss = std::find_if_not(group.begin(), group.end(), has);
      if (have == group.end() || miss == group.end()) return have != group.end();
      long line = 0;
      for (const ChannelSpec& c : s.channels)
        if (c.name.str() == name(*have)) line = c.line;
      throw InputError(file, line, s.section + "." + name(*have), why + "; " + name(*miss) + " is not mapped");
    };
    const std::vector<std::string> vectors[] = {
        {"p", "q", "r"}, {"ax", "ay", "az"}, {"x", "y", "z"}, {"vx", "vy", "vz"}};
    for (const std::vector<std::string>& g : vectors) {
      const bool body = g[0] == "p" || g[0] == "ax";
      const Eigen::Matrix3d R = body ? bodyToFrd(s.body) : worldToNed(s.world);
      if (R.isIdentity() || !requireAll(g, "a frame conversion needs all three of " + g[0] + ", " + g[1] + ", " + g[2]))
        continue;
      std::vector<double>* v[3] = {&(*cols)[name(g[0])], &(*cols)[name(g[1])], &(*cols)[name(g[2])]};
      for (std::size_t k = 0; k < v[0]->size(); ++k) {
        const Eigen::Vector3d a = R * Eigen::Vector3d((*v[0])[k], (*v[1])[k], (*v[2])[k]);
        for (int i = 0; i < 3; ++i) (*v[i])[k] = a[i];
      }
      done.push_back(
          g[0] + "," + g[1] + "," + g[2] + (tag.empty() ? "" : " (" + tag + ")") +
          (body ? " body FLU -> FRD" : std::string(" world ") + world_name[static_cast<int>(s.world)] + " -> NED"));
    }
    // Euler angles cannot be rotated on their own between these frames.
    const std::vector<std::string> euler = {"phi", "theta", "psi"};
    const auto e = std::find_if(euler.begin(), euler.end(), has);
    if (e != euler.end() && (s.world != WorldFrame::NED || s.body != BodyFrame::FRD)) {
      long line = 0;
      for (const ChannelSpec& c : s.channels)
        if (c.name.str() == name(*e)) line = c.line;
      throw InputError(file, line, s.section + "." + name(*e),
                       "Euler angles are imported only in NED/FRD; map the quaternion instead");
    }
    if (!requireAll({"qw", "qx", "qy", "qz"}, "a quaternion needs all of qw, qx, qy, qz")) continue;
    std::vector<double>* q[4] = {&(*cols)[name("qw")], &(*cols)[name("qx")], &(*cols)[name("qy")],
                                 &(*cols)[name("qz")]};
    Quat4 prev(1, 0, 0, 0);
    for (std::size_t k = 0; k < q[0]->size(); ++k) {
      const Quat4 a((*q[0])[k], (*q[1])[k], (*q[2])[k], (*q[3])[k]);
      const double n = a.norm();
      // A unit quaternion stored in float is within 1e-6 of norm 1; 10 % off is a wrong column.
      if (!(std::fabs(n - 1.0) < 0.1))
        throw InputError(src->table.file, src->table.lines[src->from + k], name("quat"),
                         "quaternion of norm " + std::to_string(n) + " (expected 1: check " + s.section +
                             " and quaternion_order in " + file + ")");
      Quat4 b = attitudeToNedFrd(a / n, s.world, s.body);
      // Sign continuity (q and -q are the same attitude) so that interpolation and
      // differentiation meet no jump; the first sample has w >= 0.
      if ((k == 0 && b[0] < 0) || (k > 0 && b.dot(prev) < 0)) b = -b;
      prev = b;
      for (int i = 0; i < 4; ++i) (*q[i])[k] = b[i];
    }
    done.push_back(std::string("qw,qx,qy,qz") + (tag.empty() ? "" : " (" + tag + ")") + " -> q_WB NED/FRD");
  }
  std::string out;
  for (const std::string& d : done) out += (out.empty() ? "" : "; ") + d;
  return out;
}

Source loadSource(const std::string& path, const Mapping& m, const SourceSpec& s, std::size_t* dropped) {
  Source src;
  src.table = readSource(path, s.header);
  const NumericTable& tb = src.table;
  std::vector<int> idx;
  for (const ChannelSpec& c : s.channels) idx.push_back(columnOf(tb, c, m, s));
  std::size_t from = 0;
  if (dropped) {
    from = m.skip_rows;
    std::vector<int> drop_cols;
    for (const std::string& k : m.drop_keys)
      for (std::size_t i = 0; i < s.channels.size(); ++i)
        if (s.channels[i].key == k) drop_cols.push_back(idx[i]);
    while (!drop_cols.empty() && from < tb.rows()) {
      int zeros = 0;
      for (const int c : drop_cols) zeros += tb.columns[static_cast<std::size_t>(c)].values[from] == 0.0 ? 1 : 0;
      const bool drop = m.drop_all ? zeros == static_cast<int>(drop_cols.size()) : zeros > 0;
      if (!drop) break;
      ++from;
    }
    if (tb.rows() - std::min(from, tb.rows()) < 2)
      throw InputError(path, 0, "",
                       "fewer than 2 rows left after skip_rows = " + std::to_string(m.skip_rows) +
                           " and drop_leading (" + m.file + ")");
    *dropped = from;
  }
  src.from = from;
  src.t = convertColumn(tb, idx[0], from, s.channels[0]);
  requireIncreasing(tb, idx[0], from, src.t);
  for (std::size_t i = 1; i < s.channels.size(); ++i)
    src.cols[s.channels[i].name.str()] = convertColumn(tb, idx[i], from, s.channels[i]);
  return src;
}

// Linear interpolation of a joined source onto the main clock. Main rows before its first or
// after its last sample, or inside a gap longer than max_gap_s, are NaN.
std::size_t resampleOnto(const std::vector<double>& t_main, const Source& j, double max_gap_s, Columns* out) {
  const std::size_t n = t_main.size();
  std::vector<std::size_t> k0(n);
  std::vector<double> frac(n, kNaN);
  std::size_t missing = 0, k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = t_main[i];
    // k stays <= size - 2 so that [k, k + 1] is a segment (the source has >= 2 rows): a main
    // row past the last sample is caught below as outside the span.
    while (k + 2 < j.t.size() && j.t[k + 1] < t) ++k;
    const bool on_sample = t == j.t[k] || t == j.t[k + 1];
    if (t < j.t.front() || t > j.t.back() || (!on_sample && j.t[k + 1] - j.t[k] > max_gap_s)) {
      ++missing;
      continue;
    }
    k0[i] = k;
    frac[i] = (t - j.t[k]) / (j.t[k + 1] - j.t[k]);
  }
  for (const auto& [name, v] : j.cols) {
    std::vector<double>& o = (*out)[name];
    o.assign(n, kNaN);
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isnan(frac[i])) o[i] = v[k0[i]] + frac[i] * (v[k0[i] + 1] - v[k0[i]]);
  }
  // nlerp: renormalise interpolated quaternions (their signs were made continuous).
  for (const auto& [name, v] : j.cols) {
    if (name.rfind("qw", 0) != 0) continue;
    const std::string tag = name.substr(2);
    std::vector<double>* q[4] = {&(*out)[name], &(*out)["qx" + tag], &(*out)["qy" + tag], &(*out)["qz" + tag]};
    for (std::size_t i = 0; i < n; ++i) {
      const double s = std::sqrt((*q[0])[i] * (*q[0])[i] + (*q[1])[i] * (*q[1])[i] + (*q[2])[i] * (*q[2])[i] +
                                 (*q[3])[i] * (*q[3])[i]);
      for (int c = 0; c < 4; ++c) (*q[c])[i] /= s;
    }
  }
  return missing;
}

bool columnLess(const std::string& a, const std::string& b) {
  ChannelName x, y;
  if (!parseChannel(a, &x) || !parseChannel(b, &y)) return a < b;
  if (x.tag != y.tag) return x.tag < y.tag;  // untagged ("") first
  if (x.base != y.base) return baseRank(x.base) < baseRank(y.base);
  return x.motor < y.motor;
}

std::string joinPath(const std::string& main, const std::string& pattern) {
  namespace fs = std::filesystem;
  const fs::path p(main);
  std::string name = pattern;
  for (std::size_t at; (at = name.find("{stem}")) != std::string::npos;) name.replace(at, 6, p.stem().string());
  return (p.parent_path() / name).string();
}

}  // namespace

ImportedLog importLog(const std::string& data_path, const std::string& mapping) {
  const Mapping m = readMapping(resolvePreset(mapping, "logs"));
  ImportedLog out;
  out.mapping = m.file;
  out.vehicle = m.vehicle;
  Source main = loadSource(data_path, m, m.main, &out.dropped_rows);
  out.source_rows = main.table.rows();
  if (out.dropped_rows)
    out.notes.push_back("dropped " + std::to_string(out.dropped_rows) + " leading row(s) (skip_rows " +
                        std::to_string(m.skip_rows) + ", drop_leading)");
  const std::string conv = convertFrames(m.main, m.file, &main);
  if (!conv.empty()) out.notes.push_back(conv);
  Columns cols = std::move(main.cols);
  if (m.has_join) {
    out.joined_file = joinPath(data_path, m.join_pattern);
    if (!std::filesystem::exists(out.joined_file))
      throw InputError(out.joined_file, 0, "",
                       "cannot open the file to join (join.file = \"" + m.join_pattern + "\" in " + m.file + ":" +
                           std::to_string(m.join_line) + ")");
    Source j = loadSource(out.joined_file, m, m.join, nullptr);
    out.joined_rows = j.table.rows();
    const std::string jc = convertFrames(m.join, m.file, &j);
    out.joined_missing = resampleOnto(main.t, j, m.join_max_gap_s, &cols);
    out.notes.push_back("joined " + out.joined_file + " (" + std::to_string(j.cols.size()) + " channels, " +
                        std::to_string(out.joined_rows) + " rows) by linear interpolation (quaternions nlerp); " +
                        std::to_string(out.joined_missing) +
                        " rows outside its span or in gaps > max_gap_s left empty" + (jc.empty() ? "" : "; " + jc));
  }
  // Euler angles for the plots and the replay, from the quaternion when not logged.
  std::vector<std::string> qtags;
  for (const auto& [name, v] : cols)
    if (name.rfind("qw", 0) == 0) qtags.push_back(name.substr(2));
  for (const std::string& tag : qtags) {
    if (cols.count("phi" + tag) || cols.count("theta" + tag) || cols.count("psi" + tag)) continue;
    const std::size_t n = cols["qw" + tag].size();
    std::vector<double> e[3] = {std::vector<double>(n), std::vector<double>(n), std::vector<double>(n)};
    for (std::size_t k = 0; k < n; ++k) {
      const Quat4 q(cols["qw" + tag][k], cols["qx" + tag][k], cols["qy" + tag][k], cols["qz" + tag][k]);
      // A missing quaternion stays missing (quatToEuler321's clamp would turn NaN into 90 deg).
      const Eigen::Vector3d a = q.allFinite() ? quatToEuler321(q) : Eigen::Vector3d::Constant(kNaN);
      for (int i = 0; i < 3; ++i) e[i][k] = a[i];
    }
    cols["phi" + tag] = std::move(e[0]);
    cols["theta" + tag] = std::move(e[1]);
    cols["psi" + tag] = std::move(e[2]);
    out.notes.push_back("phi" + tag + ", theta" + tag + ", psi" + tag + " derived from q" + tag);
  }
  const double t0 = main.t.front();
  if (m.origin_first)
    for (double& t : main.t) t -= t0;
  cols["t"] = std::move(main.t);

  LogData& d = out.log;
  d.file = data_path;
  d.meta = {{"source", data_path}, {"mapping", m.file}};
  if (!m.vehicle.empty()) d.meta.emplace_back("vehicle", m.vehicle);
  if (m.origin_first) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.9g s", t0);
    d.meta.emplace_back("time_origin", buf);
  }
  if (m.has_join) d.meta.emplace_back("join", out.joined_file);
  for (const auto& [name, v] : cols) d.columns.push_back(name);
  std::sort(d.columns.begin(), d.columns.end(), columnLess);
  std::set<int> used;
  for (const ChannelSpec& c : m.main.channels) used.insert(columnOf(main.table, c, m, m.main));
  for (std::size_t i = 0; i < main.table.columns.size(); ++i)
    if (!used.count(static_cast<int>(i))) d.ignored_columns.push_back(main.table.columns[i].name);
  d.rows = cols["t"].size();
  d.data = std::move(cols);
  return out;
}

LogTiming logTiming(const LogData& d) {
  LogTiming r;
  r.rows = d.rows;
  if (!d.has("t") || d.rows < 2) return r;
  const std::vector<double>& t = d.col("t");
  r.duration_s = t.back() - t.front();
  std::vector<double> dt(t.size() - 1);
  for (std::size_t k = 1; k < t.size(); ++k) dt[k - 1] = t[k] - t[k - 1];
  std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
  r.median_dt_s = dt[dt.size() / 2];
  r.rate_Hz = 1.0 / r.median_dt_s;
  return r;
}

void writeLogData(const LogData& d, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw InputError(path, 0, "", std::string("cannot write (") + std::strerror(errno) + ")");
  writeLogCsvHeader(f, d.meta, d.columns);
  std::vector<const std::vector<double>*> cols;
  for (const std::string& c : d.columns) cols.push_back(&d.col(c));
  for (std::size_t k = 0; k < d.rows; ++k) {
    for (std::size_t i = 0; i < cols.size(); ++i) {
      if (i) std::fputc(',', f);
      const double v = (*cols[i])[k];
      if (!std::isnan(v)) std::fprintf(f, "%.10g", v);
    }
    std::fputc('\n', f);
  }
  const bool bad = std::ferror(f) != 0;
  if (std::fclose(f) != 0 || bad) throw InputError(path, 0, "", "write failed (disk full?)");
}

}  // namespace rb
