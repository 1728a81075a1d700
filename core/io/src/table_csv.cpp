// Numeric CSV tables for the identification tools (io/table_csv.hpp).
#include "rotorbench/io/table_csv.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "rotorbench/io/input_error.hpp"
#include "rotorbench/io/text_file.hpp"

namespace rb {
namespace {

// Lower case, no spaces; the canonical form names are compared in.
std::string canonical(const std::string& s) {
  std::string out;
  for (const char c : s)
    if (!std::isspace(static_cast<unsigned char>(c)))
      out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  return out;
}

// "weight[g]" -> "weight", "thrust (gf)" -> "thrust": the name without a unit suffix.
std::string withoutUnit(const std::string& canon) {
  const std::size_t p = canon.find_first_of("[(");
  return p == std::string::npos ? canon : canon.substr(0, p);
}

std::vector<std::string> split(const std::string& line, char d) {
  std::vector<std::string> cells;
  std::string cur;
  for (const char c : line) {
    if (c == d) {
      cells.push_back(trimmed(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  cells.push_back(trimmed(cur));
  return cells;
}

char detectDelimiter(const std::string& header) {
  std::size_t best = 0;
  char d = ',';
  for (const char c : {',', ';', '\t'}) {
    std::size_t n = 0;
    for (const char h : header) n += (h == c);
    if (n > best) { best = n; d = c; }
  }
  return d;
}

NumericTable parse(std::istream& in, const std::string& name, const CsvReadOptions& o) {
  NumericTable t;
  t.file = name;
  std::string line;
  long ln = 0;
  bool have_header = false;
  std::size_t ncols = 0;
  std::vector<bool> keep_text;  // per column
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (ln == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    if (line.find('\0') != std::string::npos)
      throw InputError(name, ln, "", "binary data (NUL byte): not a CSV text file");
    const std::string tl = trimmed(line);
    if (tl.empty() || tl[0] == '#') continue;
    if (!have_header) {
      have_header = true;
      t.delimiter = detectDelimiter(line);
      std::vector<std::string> names;
      if (o.headerless_names.empty()) {
        t.header_line = ln;
        names = split(line, t.delimiter);
        while (names.size() > 1 && names.back().empty()) names.pop_back();  // trailing delimiter
        for (std::size_t i = 0; i < names.size(); ++i)
          if (names[i].empty())
            throw InputError(name, ln, "column " + std::to_string(i + 1), "empty header cell");
      } else {
        names = o.headerless_names;
      }
      ncols = names.size();
      for (const std::string& n : names) t.columns.push_back(NumericColumn{n, {}, 0, {}, 0, {}});
      keep_text.assign(ncols, false);
      for (const std::string& n : o.text_columns) {
        const int c = t.find(n);
        if (c < 0) throw InputError(name, ln, n, "no such column (have: " + t.columnList() + ")");
        keep_text[static_cast<std::size_t>(c)] = true;
      }
      if (o.headerless_names.empty()) continue;  // this line was the header
    }
    std::vector<std::string> cells = split(line, t.delimiter);
    while (cells.size() > ncols && cells.back().empty()) cells.pop_back();
    if (cells.size() != ncols)
      throw InputError(name, ln, "", "expected " + std::to_string(ncols) + " cells (as the header), got " +
                                         std::to_string(cells.size()));
    for (std::size_t c = 0; c < ncols; ++c) {
      NumericColumn& col = t.columns[c];
      const std::string& s = cells[c];
      double v = std::numeric_limits<double>::quiet_NaN();
      if (s.empty()) {
        if (col.first_empty_line == 0) col.first_empty_line = ln;
      } else {
        char* end = nullptr;
        const double x = std::strtod(s.c_str(), &end);
        if (end == s.c_str() + s.size() && std::isfinite(x)) {
          v = x;
        } else if (col.first_bad_line == 0) {
          col.first_bad_line = ln;
          col.first_bad_text = s;
        }
      }
      col.values.push_back(v);
      if (keep_text[c]) col.text.push_back(s);
    }
    t.lines.push_back(ln);
  }
  if (!have_header) throw InputError(name, 0, "", "empty file (no header, no data)");
  if (t.rows() < o.min_rows)
    throw InputError(name, ln, "", std::to_string(t.rows()) + " data rows, need at least " +
                                       std::to_string(o.min_rows));
  return t;
}

std::string shortNum(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

}  // namespace

int NumericTable::find(const std::string& name) const {
  const std::string want = canonical(name);
  const bool want_has_unit = want.find_first_of("[(") != std::string::npos;
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (canonical(columns[i].name) == want) return static_cast<int>(i);
  if (!want_has_unit)
    for (std::size_t i = 0; i < columns.size(); ++i)
      if (withoutUnit(canonical(columns[i].name)) == want) return static_cast<int>(i);
  return -1;
}

int NumericTable::findAny(const std::vector<std::string>& names) const {
  for (const std::string& n : names) {
    const int i = find(n);
    if (i >= 0) return i;
  }
  return -1;
}

std::string NumericTable::columnList() const {
  std::string s;
  for (const NumericColumn& c : columns) s += (s.empty() ? "" : ", ") + c.name;
  return s;
}

const std::vector<double>& NumericTable::requireIndex(int index) const {
  if (index < 0 || index >= static_cast<int>(columns.size()))
    throw InputError(file, header_line, "column " + std::to_string(index + 1),
                     "no such column (have: " + columnList() + ")");
  const NumericColumn& c = columns[static_cast<std::size_t>(index)];
  if (c.first_bad_line != 0)
    throw InputError(file, c.first_bad_line, c.name, "not a finite number: '" + c.first_bad_text + "'");
  if (c.first_empty_line != 0) throw InputError(file, c.first_empty_line, c.name, "empty cell");
  return c.values;
}

const std::vector<double>& NumericTable::require(const std::string& name) const {
  const int i = find(name);
  if (i < 0) throw InputError(file, header_line, name, "no such column (have: " + columnList() + ")");
  return requireIndex(i);
}

const std::vector<double>& NumericTable::requireAllowEmpty(const std::string& name) const {
  const int i = find(name);
  if (i < 0) throw InputError(file, header_line, name, "no such column (have: " + columnList() + ")");
  const NumericColumn& c = columns[static_cast<std::size_t>(i)];
  if (c.first_bad_line != 0)
    throw InputError(file, c.first_bad_line, c.name, "not a finite number: '" + c.first_bad_text + "'");
  return c.values;
}

const std::vector<std::string>& NumericTable::requireText(const std::string& name) const {
  const int i = find(name);
  if (i < 0) throw InputError(file, header_line, name, "no such column (have: " + columnList() + ")");
  const NumericColumn& c = columns[static_cast<std::size_t>(i)];
  if (c.text.size() != rows()) throw InputError(file, header_line, name, "column not read as text (a tool's bug)");
  return c.text;
}

int NumericTable::select(const std::string& given, const std::vector<std::string>& automatic, bool required,
                         const std::string& what) const {
  if (!given.empty()) {
    const int i = find(given);
    if (i < 0) throw InputError(file, header_line, given, "no such column (have: " + columnList() + ")");
    return i;
  }
  const int i = findAny(automatic);
  if (i < 0 && required) {
    std::string looked;
    for (const std::string& n : automatic) looked += (looked.empty() ? "" : ", ") + n;
    throw InputError(file, header_line, what,
                     "no " + what + " column (looked for " + looked + "; have: " + columnList() + "): name it explicitly");
  }
  return i;
}

const std::vector<double>& NumericTable::requireIncreasing(const std::string& name) const {
  const std::vector<double>& v = require(name);
  for (std::size_t k = 1; k < v.size(); ++k)
    if (!(v[k] > v[k - 1]))
      throw InputError(file, lines[k], columns[static_cast<std::size_t>(find(name))].name,
                       "time not increasing (" + shortNum(v[k]) + " after " + shortNum(v[k - 1]) + ")");
  return v;
}

NumericTable readNumericCsv(const std::string& path, const CsvReadOptions& o) {
  checkFileSize(path, o.max_bytes, o.max_bytes_what);
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, 0, "", "cannot open file");
  return parse(f, path, o);
}

NumericTable readNumericCsvString(const std::string& text, const std::string& name,
                                  const CsvReadOptions& o) {
  std::istringstream in(text);
  return parse(in, name, o);
}

}  // namespace rb
