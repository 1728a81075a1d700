// ArduPilot DataFlash record scanner (LogStructure.h): the memory-mapped file, the framing
// loop's recovery from damage, FMT records and the field layouts they define, and the FMTU /
// UNIT / MULT tables behind each field's unit and multiplier.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>

#include "dataflash_internal.hpp"
#include "rotorbench/io/input_error.hpp"

namespace rb::alog::dataflash::detail {
namespace {

constexpr std::size_t kMaxWarnings = 200;

}  // namespace

MappedFile::MappedFile(const std::string& path) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw InputError(path, 0, "file", std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw InputError(path, 0, "file", "not a regular file");
  }
  size_ = static_cast<std::size_t>(st.st_size);
  if (size_ > 0) {
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (p == MAP_FAILED) {
      ::close(fd_);
      throw InputError(path, 0, "file", std::string("cannot map: ") + std::strerror(errno));
    }
    data_ = static_cast<const std::uint8_t*>(p);
    ::madvise(p, size_, MADV_SEQUENTIAL);
  }
}
MappedFile::~MappedFile() {
  if (data_) ::munmap(const_cast<std::uint8_t*>(data_), size_);
  if (fd_ >= 0) ::close(fd_);
}

namespace {

/// Size in bytes of a format character, 0 if unknown (LogStructure.h "Format characters").
std::uint8_t charSize(char c) {
  switch (c) {
    case 'b': case 'B': case 'M': return 1;
    case 'h': case 'H': case 'c': case 'C': return 2;
    case 'i': case 'I': case 'f': case 'e': case 'E': case 'L': case 'n': return 4;
    case 'd': case 'q': case 'Q': return 8;
    case 'N': return 16;
    case 'Z': case 'a': return 64;
    default: return 0;
  }
}

/// The format's own scale of a legacy scaled character; 1 for all others.
double legacyScale(char c) {
  switch (c) {
    case 'c': case 'C': case 'e': case 'E': return 0.01;
    case 'L': return 1.0e-7;
    default: return 1.0;
  }
}
bool isIntegerChar(char c) {
  switch (c) {
    case 'b': case 'B': case 'h': case 'H': case 'i': case 'I': case 'M': case 'q': case 'Q': return true;
    default: return false;
  }
}

/// Built-in unit and multiplier tables of LogStructure.h, used when a log's FMTU refers to ids
/// whose UNIT / MULT record is not in the file (e.g. a file cut before them).
std::string builtinUnit(char id, bool& found) {
  static const std::pair<char, const char*> kUnits[] = {
      {'-', ""}, {'?', "UNKNOWN"}, {'A', "A"}, {'a', "Ah"}, {'d', "deg"}, {'b', "B"}, {'k', "deg/s"},
      {'D', "deglatitude"}, {'e', "deg/s/s"}, {'E', "rad/s"}, {'G', "Gauss"}, {'h', "degheading"},
      {'i', "A.s"}, {'J', "W.s"}, {'l', "l"}, {'L', "rad/s/s"}, {'m', "m"}, {'n', "m/s"}, {'o', "m/s/s"},
      {'O', "degC"}, {'%', "%"}, {'S', "satellites"}, {'s', "s"}, {'q', "rpm"}, {'r', "rad"},
      {'U', "deglongitude"}, {'u', "ppm"}, {'v', "V"}, {'P', "Pa"}, {'w', "Ohm"}, {'W', "Watt"},
      {'X', "W.h"}, {'y', "l/s"}, {'Y', "us"}, {'z', "Hz"}, {'#', "instance"}};
  for (const auto& u : kUnits)
    if (u.first == id) {
      found = true;
      return u.second;
    }
  found = false;
  return "";
}
double builtinMult(char id, bool& found) {
  static const std::pair<char, double> kMults[] = {
      {'-', 0}, {'?', 1}, {'2', 1e2}, {'1', 1e1}, {'0', 1e0}, {'A', 1e-1}, {'B', 1e-2}, {'C', 1e-3},
      {'D', 1e-4}, {'E', 1e-5}, {'F', 1e-6}, {'G', 1e-7}, {'I', 1e-9}, {'!', 3.6}, {'/', 3600}};
  for (const auto& m : kMults)
    if (m.first == id) {
      found = true;
      return m.second;
    }
  found = false;
  return 1.0;
}

/// A MULT value that is exactly a float was written from a float constant: return the shortest
/// decimal that rounds to that float (0.10000000149011612 -> 0.1), as a double.
double snapMultiplier(double m) {
  if (!std::isfinite(m) || m == 0.0) return m;
  const float f = static_cast<float>(m);
  if (static_cast<double>(f) != m) return m;
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, f);
  if (r.ec != std::errc()) return m;
  double d = m;
  std::from_chars(buf, r.ptr, d);
  return d;
}

}  // namespace

std::string hex2(std::uint8_t b) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%02X", b);
  return buf;
}

std::string_view fixedString(const std::uint8_t* p, std::size_t n) {
  const void* z = std::memchr(p, 0, n);
  const std::size_t len = z ? static_cast<std::size_t>(static_cast<const std::uint8_t*>(z) - p) : n;
  return std::string_view(reinterpret_cast<const char*>(p), len);
}

std::int64_t toInt64(double v) {
  if (!(v == v)) return 0;
  if (v >= 9.2e18) return std::numeric_limits<std::int64_t>::max();
  if (v <= -9.2e18) return std::numeric_limits<std::int64_t>::min();
  return static_cast<std::int64_t>(v);
}

Scanner::Scanner(const std::string& path) : path_(path), file_(path) {
  const std::size_t n = file_.size();
  if (n == 0) throw InputError(path_, 0, "head", "offset 0: empty file, expected a DataFlash log (head bytes 0xA3 0x95)");
  const std::uint8_t* d = file_.data();
  if (n < 2 || d[0] != kHead1 || d[1] != kHead2)
    throw InputError(path_, 0, "head",
                     "offset 0: not a DataFlash log: expected head bytes 0xA3 0x95, found " + hex2(d[0]) +
                         (n >= 2 ? " " + hex2(d[1]) : std::string(" and end of file")));
  // FMT describes itself (LogStructure.h log_Format); define it before the first record.
  defineFormat(kFmtId, kFmtLength, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns", 0);
}

/// Unit label of field `i` of `f` (FMTU -> UNIT record, else LogStructure.h's table).
std::string Scanner::unitOf(const MessageFormat& f, std::size_t i) const {
  const int c = charIndex(f, i);
  if (c < 0 || static_cast<std::size_t>(c) >= f.unit_ids.size()) return "";
  const char id = f.unit_ids[static_cast<std::size_t>(c)];
  if (id == '-') return "";
  const auto it = units_.find(id);
  if (it != units_.end()) return it->second;
  bool found = false;
  return builtinUnit(id, found);
}

/// The multiplier read() applies to field `i` of `f` (see the header for the rules).
double Scanner::multiplierOf(const MessageFormat& f, std::size_t i) const {
  const FieldLayout& fl = f.fields[i];
  if (isLegacyScaled(fl.type)) return fl.scale;
  if (isStringChar(fl.type)) return 1.0;
  const int c = charIndex(f, i);
  if (c < 0 || static_cast<std::size_t>(c) >= f.mult_ids.size()) return 1.0;
  const char id = f.mult_ids[static_cast<std::size_t>(c)];
  if (id == '-' || id == '?') return 1.0;
  double m = 1.0;
  const auto it = mults_.find(id);
  if (it != mults_.end()) {
    m = it->second;
  } else {
    bool found = false;
    m = builtinMult(id, found);
  }
  return (m == 0.0 || !std::isfinite(m)) ? 1.0 : m;
}

int Scanner::charIndex(const MessageFormat& f, std::size_t i) const {
  const FormatSlot& s = slots_[f.id];
  if (s.fmt.get() == &f && i < s.field_char.size()) return s.field_char[i];
  // a format replaced by a later FMT: recompute from its format string
  int c = 0;
  std::size_t field = 0;
  for (char ch : f.format) {
    const std::size_t nf = ch == 'a' ? 32 : 1;
    if (i < field + nf) return c;
    field += nf;
    ++c;
  }
  return -1;
}

// A record at pos of `len` bytes whose span holds the start of a valid record at `inner`:
// a gap cut it short, so it is dropped and reading resumes at inner.
void Scanner::dropCutShort(std::size_t pos, const std::string& name, std::size_t len, std::size_t inner) {
  warn(pos, name + " record (" + std::to_string(len) + " bytes) is cut short by a record starting at offset " +
                std::to_string(inner) + "; dropped, " + std::to_string(inner - pos) + " bytes skipped");
  skipped_ += inner - pos;
}

void Scanner::warn(std::size_t offset, const std::string& what) {
  if (warnings_.size() >= kMaxWarnings) {
    ++suppressed_;
    return;
  }
  warnings_.push_back("offset " + std::to_string(offset) + ": " + what);
}

/// A plausible record start: head bytes, a defined id, and its successor (or the end of the
/// file) where its length says.
bool Scanner::validStart(std::size_t p) const {
  const std::uint8_t* d = file_.data();
  const std::size_t n = file_.size();
  if (p + 3 > n || d[p] != kHead1 || d[p + 1] != kHead2) return false;
  const FormatSlot& s = slots_[d[p + 2]];
  if (!s.fmt) return false;
  const std::size_t end = p + s.fmt->length;
  if (end + 2 > n) return true;  // runs to (or past) the end of the file: reported as truncated
  return d[end] == kHead1 && d[end + 1] == kHead2;
}

std::size_t Scanner::findValid(std::size_t from, std::size_t to) const {
  const std::uint8_t* d = file_.data();
  std::size_t p = from;
  while (p < to) {
    const void* hit = std::memchr(d + p, kHead1, to - p);
    if (!hit) return kNone;
    p = static_cast<std::size_t>(static_cast<const std::uint8_t*>(hit) - d);
    if (validStart(p)) return p;
    ++p;
  }
  return kNone;
}

std::size_t Scanner::resync(std::size_t pos, const std::string& why) {
  const std::size_t n = file_.size();
  const std::size_t p = findValid(pos + 1, n);
  if (p == kNone) {
    warn(pos, why + "; no valid record follows, " + std::to_string(n - pos) + " bytes skipped to end of file");
    skipped_ += n - pos;
    return n;
  }
  warn(pos, why + "; skipped " + std::to_string(p - pos) + " bytes, resynchronised at offset " + std::to_string(p));
  skipped_ += p - pos;
  return p;
}

int Scanner::fieldByName(const MessageFormat& f, const char* name) {
  for (std::size_t i = 0; i < f.fields.size(); ++i)
    if (f.fields[i].name == name) return static_cast<int>(i);
  return -1;
}

void Scanner::handleFmt(const std::uint8_t* rec, std::size_t offset) {
  const std::uint8_t type = rec[3];
  const std::uint8_t length = rec[4];
  const std::string name(fixedString(rec + 5, 4));
  const std::string format(fixedString(rec + 9, 16));
  const std::string labels(fixedString(rec + 25, 64));
  if (type == kFmtId) {
    if (length != kFmtLength || format != "BBnNZ")
      warn(offset, "FMT redefines the FMT record itself (length " + std::to_string(length) + ", format '" + format +
                       "'); ignored, LogStructure.h's layout is kept");
    return;
  }
  FormatSlot& s = slots_[type];
  if (s.fmt && s.fmt->length == length && s.fmt->name == name && s.fmt->format == format && s.fmt->labels == labels)
    return;  // identical re-emission
  if (s.fmt && s.fmt->name == name && (s.fmt->format != format || s.fmt->length != length))
    warn(offset, "FMT redefines type " + std::to_string(type) + " '" + name + "' from format '" + s.fmt->format +
                     "' to '" + format + "'");
  defineFormat(type, length, name, format, labels, offset);
}

// Defines (or redefines) message id `type` from an FMT record (LogStructure.h log_Format):
// lays out its fields, checks the layout against the declared length, then picks its time and
// instance columns.
void Scanner::defineFormat(std::uint8_t type, std::uint16_t length, const std::string& name, const std::string& format,
                           const std::string& labels, std::size_t offset) {
  FormatSlot& s = slots_[type];
  if (s.fmt) retired_.push_back(std::move(s.fmt));  // keep pointers handed out valid
  s = FormatSlot{};
  s.fmt = std::make_unique<MessageFormat>();
  MessageFormat& f = *s.fmt;
  f.id = type;
  f.length = length;
  f.name = name;
  f.format = format;
  f.labels = labels;

  const std::vector<std::string> cols = splitLabels(labels);
  bool ok = layoutFields(s, cols);
  if (ok && length < 3) {
    ok = false;
    s.why_not = "declared length " + std::to_string(length) + " is shorter than the 3 head bytes";
  }
  if (length < 3) {
    // cannot even frame such records: forget the type so they count as unknown ids
    warn(offset, "FMT for type " + std::to_string(type) + " '" + name + "' declares length " +
                     std::to_string(length) + ", shorter than the 3 head bytes; ignored");
    s.fmt.reset();
    return;
  }
  f.decodable = ok;
  s.role = name == "FMTU" ? FormatSlot::kFmtu : name == "UNIT" ? FormatSlot::kUnit
           : name == "MULT" ? FormatSlot::kMult : FormatSlot::kData;
  if (!ok) {
    f.fields.clear();
    s.field_char.clear();
    warn(offset, "FMT for type " + std::to_string(type) + " '" + name + "': " + s.why_not +
                     "; its records will be skipped");
    return;
  }
  if (cols.size() != format.size())
    warn(offset, "FMT for type " + std::to_string(type) + " '" + name + "' has " + std::to_string(cols.size()) +
                     " labels for " + std::to_string(format.size()) + " format characters");
  pickTimeField(f);
  pickInstanceField(f);
}

// The comma-separated column labels of an FMT record (log_Format "labels"), empty ones kept.
std::vector<std::string> Scanner::splitLabels(const std::string& labels) {
  std::vector<std::string> cols;
  std::size_t b = 0;
  while (b <= labels.size() && !labels.empty()) {
    const std::size_t e = labels.find(',', b);
    cols.push_back(labels.substr(b, e == std::string::npos ? std::string::npos : e - b));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return cols;
}

// Lays out the fields of s.fmt from its format characters (LogStructure.h "Format characters";
// 'a' is an array of 32 int16), after the 3 head bytes. False with s.why_not set if a character
// is unknown or the layout does not fill the declared length.
bool Scanner::layoutFields(FormatSlot& s, const std::vector<std::string>& cols) {
  MessageFormat& f = *s.fmt;
  const std::string& format = f.format;
  std::size_t off = 3;
  bool ok = true;
  for (std::size_t c = 0; c < format.size(); ++c) {
    const char ch = format[c];
    const std::uint8_t sz = charSize(ch);
    if (sz == 0) {
      ok = false;
      s.why_not = std::string("unknown format character '") + ch + "'";
      break;
    }
    const std::string label = c < cols.size() && !cols[c].empty() ? cols[c] : "field" + std::to_string(c);
    if (ch == 'a') {
      for (int k = 0; k < 32; ++k) {
        f.fields.push_back(FieldLayout{label + "[" + std::to_string(k) + "]", 'h',
                                       static_cast<std::uint16_t>(off + 2 * k), 2, 1.0});
        s.field_char.push_back(static_cast<std::uint16_t>(c));
      }
    } else {
      f.fields.push_back(FieldLayout{label, ch, static_cast<std::uint16_t>(off), sz, legacyScale(ch)});
      s.field_char.push_back(static_cast<std::uint16_t>(c));
    }
    off += sz;
  }
  if (ok && off != f.length) {
    ok = false;
    s.why_not = "format '" + format + "' needs " + std::to_string(off) + " bytes but the FMT declares length " +
                std::to_string(f.length);
  }
  return ok;
}

// Time column: the first integer TimeUS field, else the first integer TimeMS field.
void Scanner::pickTimeField(MessageFormat& f) {
  for (std::size_t i = 0; i < f.fields.size(); ++i) {
    if (!isIntegerChar(f.fields[i].type)) continue;
    if (f.time_field < 0 && f.fields[i].name == "TimeUS") {
      f.time_field = static_cast<int>(i);
      f.time_scale = 1e-6;
    }
  }
  if (f.time_field < 0)
    for (std::size_t i = 0; i < f.fields.size(); ++i)
      if (isIntegerChar(f.fields[i].type) && f.fields[i].name == "TimeMS") {
        f.time_field = static_cast<int>(i);
        f.time_scale = 1e-3;
        break;
      }
}

// Instance column by label (LogStructure.h naming); FMTU '#' may override it before the first
// record of the type.
void Scanner::pickInstanceField(MessageFormat& f) {
  static const char* kInstanceLabels[] = {"I", "Instance", "Inst", "C", "IMU"};
  for (const char* lab : kInstanceLabels) {
    const int k = fieldByName(f, lab);
    if (k >= 0 && isIntegerChar(f.fields[static_cast<std::size_t>(k)].type)) {
      f.instance_field = k;
      break;
    }
  }
}

void Scanner::handleFmtu(const MessageFormat& fu, const std::uint8_t* rec) {
  const int it = fieldByName(fu, "FmtType");
  const int iu = fieldByName(fu, "UnitIds");
  const int im = fieldByName(fu, "MultIds");
  if (it < 0) return;
  const double tv = readNumber(fu, rec, static_cast<std::size_t>(it));
  if (!(tv >= 0 && tv <= 255)) return;
  FormatSlot& s = slots_[static_cast<std::size_t>(tv)];
  if (!s.fmt || !s.fmt->decodable) return;
  MessageFormat& f = *s.fmt;
  auto str = [&](int i) {
    const FieldLayout& fl = fu.fields[static_cast<std::size_t>(i)];
    return isStringChar(fl.type) ? std::string(fixedString(rec + fl.offset, fl.size)) : std::string();
  };
  if (iu >= 0) f.unit_ids = str(iu);
  if (im >= 0) f.mult_ids = str(im);
  if (!s.instance_locked && iu >= 0) {
    // before the first record of the type the log's own declaration decides: the integer
    // field with unit '#', or none (e.g. RMGH's "C" is not an instance)
    f.instance_field = -1;
    const std::size_t c = f.unit_ids.find('#');
    if (c != std::string::npos) {
      for (std::size_t i = 0; i < f.fields.size(); ++i)
        if (s.field_char[i] == c) {
          if (isIntegerChar(f.fields[i].type)) f.instance_field = static_cast<int>(i);
          break;
        }
    }
  }
}

void Scanner::handleUnit(const MessageFormat& f, const std::uint8_t* rec) {
  const int ii = fieldByName(f, "Id");
  const int il = fieldByName(f, "Label");
  if (ii < 0 || il < 0) return;
  const FieldLayout& lf = f.fields[static_cast<std::size_t>(il)];
  if (!isStringChar(lf.type)) return;
  const char id = static_cast<char>(toInt64(readNumber(f, rec, static_cast<std::size_t>(ii))));
  units_[id] = std::string(fixedString(rec + lf.offset, lf.size));
}

void Scanner::handleMult(const MessageFormat& f, const std::uint8_t* rec) {
  const int ii = fieldByName(f, "Id");
  const int im = fieldByName(f, "Mult");
  if (ii < 0 || im < 0) return;
  const char id = static_cast<char>(toInt64(readNumber(f, rec, static_cast<std::size_t>(ii))));
  mults_[id] = snapMultiplier(readNumber(f, rec, static_cast<std::size_t>(im)));
}

}  // namespace rb::alog::dataflash::detail
