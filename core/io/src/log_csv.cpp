#include "rotorbench/io/log_csv.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>

#include "rotorbench/io/input_error.hpp"

namespace rb {

const char* inputColumnPrefix(InputKind k) {
  switch (k) {
    case InputKind::Voltage: return "u";
    case InputKind::Throttle: return "thr";
    case InputKind::Duty: return "duty";
    case InputKind::Speed: return "wcmd";
    case InputKind::Thrust: return "T";  // thrust commands; also the thrust column family
  }
  return "u";
}

void writeLogCsvHeader(std::FILE* f, const std::vector<std::pair<std::string, std::string>>& meta,
                       const std::vector<std::string>& columns) {
  std::fprintf(f, "# format: rotorbench log csv v1\n");
  for (const auto& [k, v] : meta)
    if (k != "format") std::fprintf(f, "# %s: %s\n", k.c_str(), v.c_str());
  for (std::size_t i = 0; i < columns.size(); ++i) std::fprintf(f, "%s%s", i ? "," : "", columns[i].c_str());
  std::fprintf(f, "\n");
}

LogCsvWriter::~LogCsvWriter() { close(); }

std::vector<std::string> logCsvColumns(int n, InputKind input, bool closed_loop) {
  std::vector<std::string> columns{"t"};
  const auto numbered = [&](const std::string& prefix) {
    for (int i = 1; i <= n; ++i) columns.push_back(prefix + std::to_string(i));
  };
  if (input != InputKind::Thrust) numbered(inputColumnPrefix(input));
  numbered("w");
  numbered("T");
  for (const char* c : {"qw", "qx", "qy", "qz", "phi", "theta", "psi", "p", "q", "r", "x", "y", "z", "vx", "vy", "vz",
                        "ax", "ay", "az", "vbat"})
    columns.push_back(c);
  if (closed_loop)
    for (const char* c : {"phi_sp", "theta_sp", "psi_sp", "p_sp", "q_sp", "r_sp"}) columns.push_back(c);
  return columns;
}

std::string LogCsvWriter::open(const std::string& path, const std::vector<std::pair<std::string, std::string>>& meta,
                               int n, InputKind input, bool closed_loop) {
  close();
  f_ = std::fopen(path.c_str(), "w");
  if (!f_) return path + ": cannot write (" + std::strerror(errno) + ")";
  // Our own buffer, larger than the rows between two flushes, so stdio never writes half a row.
  buf_.assign(std::size_t(1) << 21, '\0');
  std::setvbuf(f_, buf_.data(), _IOFBF, buf_.size());
  n_ = n;
  input_ = input;
  closed_loop_ = closed_loop;
  const std::vector<std::string> columns = logCsvColumns(n, input, closed_loop);
  writeLogCsvHeader(f_, meta, columns);
  std::fflush(f_);
  return "";
}

void LogCsvWriter::write(const LogRow& r) {
  if (!f_) return;
  char buf[4096];
  int k = std::snprintf(buf, sizeof buf, "%.6f", r.t_s);
  if (input_ != InputKind::Thrust)
    for (int i = 0; i < n_; ++i) k += std::snprintf(buf + k, sizeof buf - k, ",%.6g", r.u[i]);
  for (int i = 0; i < n_; ++i) k += std::snprintf(buf + k, sizeof buf - k, ",%.6g", r.w_rad_s[i]);
  for (int i = 0; i < n_; ++i) k += std::snprintf(buf + k, sizeof buf - k, ",%.6g", r.thrust_N[i]);
  k += std::snprintf(buf + k, sizeof buf - k, ",%.9g,%.9g,%.9g,%.9g", r.q_WB[0], r.q_WB[1], r.q_WB[2], r.q_WB[3]);
  const Eigen::Vector3d* vecs[] = {&r.euler_rad, &r.omega_B_rad_s, &r.p_W_m, &r.v_W_m_s, &r.specific_force_B};
  for (const Eigen::Vector3d* v : vecs)
    k += std::snprintf(buf + k, sizeof buf - k, ",%.7g,%.7g,%.7g", (*v)[0], (*v)[1], (*v)[2]);
  k += std::snprintf(buf + k, sizeof buf - k, ",%.6g", r.vbat_V);
  if (closed_loop_)
    k += std::snprintf(buf + k, sizeof buf - k, ",%.6g,%.6g,%.6g,%.6g,%.6g,%.6g", r.euler_sp_rad[0],
                       r.euler_sp_rad[1], r.euler_sp_rad[2], r.rate_sp_rad_s[0], r.rate_sp_rad_s[1],
                       r.rate_sp_rad_s[2]);
  buf[k++] = '\n';
  std::fwrite(buf, 1, static_cast<std::size_t>(k), f_);
  if (++rows_since_flush_ >= 256) flush();
}

void LogCsvWriter::flush() {
  if (f_) std::fflush(f_);
  rows_since_flush_ = 0;
}

void LogCsvWriter::close() {
  if (f_) std::fclose(f_);
  f_ = nullptr;
}

bool isLogColumn(const std::string& c) {
  static const std::set<std::string> fixed = {"t", "qw", "qx", "qy", "qz", "phi", "theta", "psi", "p", "q", "r",
                                              "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "vbat",
                                              "phi_sp", "theta_sp", "psi_sp", "p_sp", "q_sp", "r_sp"};
  if (fixed.count(c)) return true;
  for (const char* pre : {"u", "thr", "w", "wcmd", "T", "duty"}) {
    const std::size_t L = std::strlen(pre);
    if (c.size() == L + 1 && c.compare(0, L, pre) == 0 && c[L] >= '1' && c[L] <= '8') return true;
  }
  return false;
}

namespace {
std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : line) {
    if (ch == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (ch != '\r') {
      cur.push_back(ch);
    }
  }
  out.push_back(cur);
  for (std::string& s : out) {
    const std::size_t a = s.find_first_not_of(" \t");
    const std::size_t b = s.find_last_not_of(" \t");
    s = a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
  }
  return out;
}

// Plausibility bounds of Log CSV v1 channels (SI). A value outside is a unit error at the
// source (the usual ones are named in the hint), never a flight: refusing it is the only way
// not to fit a model to deg/s read as rad/s.
struct ChannelLimit {
  double lo, hi;
  const char* unit;
  const char* hint;
};

std::string limitText(const ChannelLimit& l) {
  char b[96];
  std::snprintf(b, sizeof b, "%g..%g %s", l.lo, l.hi, l.unit);
  return b;
}

bool hasPrefix(const std::string& c, const char* pre) {
  const std::size_t L = std::strlen(pre);
  return c.size() == L + 1 && c.compare(0, L, pre) == 0;
}

const ChannelLimit* channelLimit(const std::string& c) {
  // 250 rad/s: past the simulator's divergence threshold (RunOptions, 200 rad/s) and seven times
  // the range of the usual MEMS gyros (2000 deg/s = 35 rad/s), so a file our own diverged run
  // wrote still reads; rates in deg/s beyond it are caught.
  static const ChannelLimit rate{-250.0, 250.0, "rad/s", "deg/s logged as rad/s?"};
  // 1e4 rad/s = 95 000 rpm, above any multirotor motor; hover speeds in rpm are 5000-30 000.
  static const ChannelLimit speed{-1e4, 1e4, "rad/s", "rpm logged as rad/s?"};
  static const ChannelLimit throttle{-0.05, 1.05, "(fraction)", "throttle is a fraction 0..1: percent or PWM logged?"};
  static const ChannelLimit volt{-100.0, 100.0, "V", "mV logged as V?"};
  static const ChannelLimit tilt{-3.3, 3.3, "rad", "degrees logged as rad?"};  // |phi|, |theta| <= pi
  static const ChannelLimit accel{-2000.0, 2000.0, "m/s^2", "specific force over 200 g: mm/s^2 or raw counts logged?"};
  static const ChannelLimit vel{-300.0, 300.0, "m/s", "speed over 300 m/s: mm/s or cm/s logged?"};
  static const ChannelLimit thrust{-1e4, 1e4, "N", "thrust over 10 kN: grams or mN logged as N?"};
  if (c == "p" || c == "q" || c == "r" || c == "p_sp" || c == "q_sp" || c == "r_sp") return &rate;
  if (c == "phi" || c == "theta" || c == "phi_sp" || c == "theta_sp") return &tilt;
  if (c == "ax" || c == "ay" || c == "az") return &accel;
  if (c == "vx" || c == "vy" || c == "vz") return &vel;
  if (c == "vbat" || hasPrefix(c, "u")) return &volt;
  if (hasPrefix(c, "w") || hasPrefix(c, "wcmd")) return &speed;
  if (hasPrefix(c, "thr") || hasPrefix(c, "duty")) return &throttle;
  if (hasPrefix(c, "T")) return &thrust;
  return nullptr;
}
}  // namespace

std::string implausibleValue(const std::string& channel, double v) {
  const ChannelLimit* lim = channelLimit(channel);
  if (!lim || (v >= lim->lo && v <= lim->hi)) return "";
  return "outside " + limitText(*lim) + ": " + lim->hint;
}

namespace {
// State of readLogCsv shared by its stages: the header and, per header cell, where its
// values go and which plausibility bound they meet.
struct CsvReader {
  const std::string& path;
  LogData& d;
  std::vector<std::string> header;
  std::vector<int> slot;  // header index -> recognised column index or -1
  std::vector<std::vector<double>*> cols;
  std::size_t t_cell = 0;  // header index of the t column
  std::vector<const ChannelLimit*> limits;  // header index -> plausibility bound or null
};

// Stage 1: a NUL anywhere means binary data: report the line it is on before parsing anything,
// then rewind the stream.
void rejectNulBytes(std::ifstream& f, const std::string& path) {
  char chunk[65536];
  long nl = 1;
  while (f.read(chunk, sizeof chunk) || f.gcount() > 0) {
    const std::streamsize n = f.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      if (chunk[i] == '\0') throw InputError(path, nl, "", "binary data (NUL byte), not a CSV file");
      if (chunk[i] == '\n') ++nl;
    }
  }
  f.clear();
  f.seekg(0);
}

// Stage 2: a "# key: value" comment line before the header is metadata.
void readMetaLine(const std::string& line, LogData& d) {
  const std::size_t colon = line.find(':');
  if (colon != std::string::npos) {
    std::string k = line.substr(1, colon - 1), v = line.substr(colon + 1);
    k.erase(0, k.find_first_not_of(' '));
    v.erase(0, v.find_first_not_of(' '));
    d.meta.emplace_back(k, v);
  }
}

// Stage 3a: the header row must be ','-separated text, not numbers or binary data.
void checkHeaderLine(const std::string& path, const std::string& line, long ln) {
  if (line.find(',') == std::string::npos)
    for (const char* dl : {";", "\t"})
      if (line.find(dl) != std::string::npos)
        throw InputError(path, ln, "", std::string("cells separated by '") + (dl[0] == '\t' ? "\\t" : dl) +
                                           "': Log CSV v1 separates them by ','");
  for (unsigned char ch : line)
    if ((ch < 0x20 && ch != '\t' && ch != '\r') || ch == 0x7f)
      throw InputError(path, ln, "", "binary data, not a CSV file");
}

// Stage 3b: split the header, map each recognised column to its data vector and bound.
void readHeader(CsvReader& s, const std::string& line, long ln) {
  checkHeaderLine(s.path, line, ln);
  s.header = splitCsv(line);
  {
    char* end = nullptr;
    std::strtod(s.header[0].c_str(), &end);
    if (!s.header[0].empty() && end && *end == '\0')
      throw InputError(s.path, ln, "t", "no header row (first row is numbers; Log CSV v1 needs column names)");
  }
  std::set<std::string> seen;
  for (const std::string& h : s.header) {
    if (h.empty()) throw InputError(s.path, ln, "", "empty column name in the header");
    if (!seen.insert(h).second) throw InputError(s.path, ln, h, "duplicate column");
    if (isLogColumn(h)) {
      s.d.columns.push_back(h);
      s.cols.push_back(&s.d.data[h]);
      s.slot.push_back(static_cast<int>(s.cols.size()) - 1);
    } else {
      s.d.ignored_columns.push_back(h);
      s.slot.push_back(-1);
    }
  }
  for (std::size_t i = 0; i < s.header.size(); ++i) {
    if (s.header[i] == "t") s.t_cell = i;
    s.limits.push_back(s.slot[i] >= 0 ? channelLimit(s.header[i]) : nullptr);
  }
  if (!s.d.has("t")) throw InputError(s.path, ln, "t", "missing time column 't'");
}

// Stage 4a: parse the recognised cells of one data row (empty = NaN) and append them.
void readRowCells(CsvReader& s, const std::vector<std::string>& cells, long ln) {
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (s.slot[i] < 0) continue;
    double v = std::numeric_limits<double>::quiet_NaN();
    if (!cells[i].empty()) {
      char* end = nullptr;
      errno = 0;
      v = std::strtod(cells[i].c_str(), &end);
      if (end == cells[i].c_str() || *end != '\0')
        throw InputError(s.path, ln, s.header[i], "\"" + cells[i] + "\" is not a number");
      if (!std::isfinite(v))
        throw InputError(s.path, ln, s.header[i], "\"" + cells[i] + "\" is not finite (leave the cell empty for missing)");
      if (const ChannelLimit* lim = s.limits[i]; lim && !(v >= lim->lo && v <= lim->hi))
        throw InputError(s.path, ln, s.header[i], "\"" + cells[i] + "\" is outside " + limitText(*lim) + ": " + lim->hint);
    }
    s.cols[static_cast<std::size_t>(s.slot[i])]->push_back(v);
  }
}

// Stage 4b: check the row just appended: unit quaternion, time present and increasing.
void checkRow(CsvReader& s, const std::vector<std::string>& cells, long ln) {
  LogData& d = s.d;
  if (d.has("qw") && d.has("qx") && d.has("qy") && d.has("qz")) {
    // q_WB is a unit quaternion; a norm off by more than 1 % is a wrong column or order.
    const double n = std::sqrt(d.data["qw"].back() * d.data["qw"].back() + d.data["qx"].back() * d.data["qx"].back() +
                               d.data["qy"].back() * d.data["qy"].back() + d.data["qz"].back() * d.data["qz"].back());
    if (std::abs(n - 1.0) > 0.01) {
      char b[64];
      std::snprintf(b, sizeof b, "%.4g", n);
      throw InputError(s.path, ln, "qw", std::string("quaternion norm ") + b + ", not 1 (q_WB must be a unit quaternion)");
    }
  }
  const std::vector<double>& t = d.data["t"];
  if (std::isnan(t.back())) throw InputError(s.path, ln, "t", "time is missing");
  if (t.size() >= 2 && !(t.back() > t[t.size() - 2]))
    throw InputError(s.path, ln, "t", "time does not increase (" + cells[s.t_cell] + " after " +
                                          std::to_string(t[t.size() - 2]) + ")");
}

// Stage 4: one data row: cell count, values, row checks.
void readDataRow(CsvReader& s, const std::string& line, long ln) {
  const std::vector<std::string> cells = splitCsv(line);
  if (cells.size() != s.header.size())
    throw InputError(s.path, ln, "", "expected " + std::to_string(s.header.size()) + " cells, got " +
                                         std::to_string(cells.size()));
  readRowCells(s, cells, ln);
  checkRow(s, cells, ln);
  ++s.d.rows;
}
}  // namespace

LogData readLogCsv(const std::string& path) {
  checkFileSize(path, kMaxLogFileBytes, "a log");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, 0, "", "cannot open file");
  rejectNulBytes(f, path);
  LogData d;
  d.file = path;
  CsvReader s{path, d, {}, {}, {}, 0, {}};
  std::string line;
  long ln = 0;
  while (std::getline(f, line)) {
    ++ln;
    if (ln == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // UTF-8 byte-order mark (spreadsheet export)
    if (line.find('\0') != std::string::npos) throw InputError(path, ln, "", "binary data (NUL byte), not a CSV file");
    if (line.empty() || line == "\r") continue;
    if (s.header.empty() && line[0] == '#') {
      readMetaLine(line, d);
      continue;
    }
    if (s.header.empty()) {
      readHeader(s, line, ln);
      continue;
    }
    readDataRow(s, line, ln);
  }
  if (s.header.empty()) throw InputError(path, ln, "", "empty file (no header row)");
  return d;
}

}  // namespace rb
