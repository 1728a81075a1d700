// Internal to the ArduPilot DataFlash reader (dataflash*.cpp): the format's constants, the
// memory-mapped file, field loads and the record scanner (framing, formats, units and
// multipliers, damage). Public interface: logs/dataflash.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "rotorbench/logs/dataflash.hpp"

namespace rb::alog::dataflash::detail {

constexpr std::uint8_t kHead1 = 0xA3;  // LogStructure.h HEAD_BYTE1
constexpr std::uint8_t kHead2 = 0x95;  // HEAD_BYTE2
constexpr std::uint8_t kFmtId = 128;   // LOG_FORMAT_MSG
constexpr std::uint16_t kFmtLength = 89;  // sizeof(log_Format): 3 + 1 + 1 + 4 + 16 + 64
const double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- memory-mapped input (read-only; no copy of the file is made) ----
class MappedFile {
 public:
  explicit MappedFile(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  int fd_ = -1;
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

// ---- little-endian loads (the log is written little-endian by every ArduPilot board) ----
template <class T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

/// Numeric value of field i: raw * legacy scale (double(raw) * 0.01 etc., as pymavlink); NaN for strings.
inline double readNumber(const MessageFormat& f, const std::uint8_t* rec, std::size_t i) {
  const FieldLayout& fl = f.fields[i];
  const std::uint8_t* p = rec + fl.offset;
  switch (fl.type) {
    case 'b': return load<std::int8_t>(p);
    case 'B': case 'M': return load<std::uint8_t>(p);
    case 'h': return load<std::int16_t>(p);
    case 'H': return load<std::uint16_t>(p);
    case 'i': return load<std::int32_t>(p);
    case 'I': return load<std::uint32_t>(p);
    case 'q': return static_cast<double>(load<std::int64_t>(p));
    case 'Q': return static_cast<double>(load<std::uint64_t>(p));
    case 'f': return static_cast<double>(load<float>(p));
    case 'd': return load<double>(p);
    case 'c': return static_cast<double>(load<std::int16_t>(p)) * 0.01;
    case 'C': return static_cast<double>(load<std::uint16_t>(p)) * 0.01;
    case 'e': return static_cast<double>(load<std::int32_t>(p)) * 0.01;
    case 'E': return static_cast<double>(load<std::uint32_t>(p)) * 0.01;
    case 'L': return static_cast<double>(load<std::int32_t>(p)) * 1.0e-7;
    default: return kNaN;
  }
}

inline bool isLegacyScaled(char c) { return c == 'c' || c == 'C' || c == 'e' || c == 'E' || c == 'L'; }
inline bool isStringChar(char c) { return c == 'n' || c == 'N' || c == 'Z'; }

std::string hex2(std::uint8_t b);
/// Bytes up to the first NUL of a fixed-size char array.
std::string_view fixedString(const std::uint8_t* p, std::size_t n);
/// Float to integer without undefined behaviour for NaN or out-of-range values (-> 0 / clamped).
std::int64_t toInt64(double v);

/// What the scanner knows per message id beyond the public MessageFormat.
struct FormatSlot {
  std::unique_ptr<MessageFormat> fmt;
  std::vector<std::uint16_t> field_char;  ///< format-character index of each field (for FMTU ids)
  bool instance_locked = false;           ///< a record was delivered: the instance column is fixed
  std::string why_not;                    ///< reason when !decodable
  std::uint64_t undecodable_records = 0;
  std::uint64_t first_undecodable_offset = 0;
  enum Role : std::uint8_t { kData, kFmtu, kUnit, kMult } role = kData;  ///< records the scanner itself interprets
};

/// The framing loop shared by readInfo, read and visit. Owns the formats seen so far, the
/// UNIT/MULT tables and the damage report.
class Scanner {
 public:
  explicit Scanner(const std::string& path);

  /// cb(const MessageFormat&, const std::uint8_t* record, std::uint64_t offset, double time_s)
  template <class Callback>
  void run(const Callback& cb) {
    const std::uint8_t* d = file_.data();
    const std::size_t n = file_.size();
    std::size_t pos = 0;
    while (pos < n) {
      const std::size_t left = n - pos;
      if (left < 3) {
        warn(pos, "truncated record header, " + std::to_string(left) + " byte" + (left == 1 ? "" : "s") +
                      " left at end of file (expected 3 head bytes)");
        skipped_ += left;
        break;
      }
      if (d[pos] != kHead1 || d[pos + 1] != kHead2) {
        pos = resync(pos, "expected head bytes 0xA3 0x95, found " + hex2(d[pos]) + " " + hex2(d[pos + 1]));
        continue;
      }
      const std::uint8_t id = d[pos + 2];
      FormatSlot* slot = slots_[id].fmt ? &slots_[id] : nullptr;
      if (!slot) {
        pos = resync(pos, "message id " + std::to_string(id) + " is not defined by any FMT record before it");
        continue;
      }
      const std::size_t len = slot->fmt->length;
      if (len > left) {
        // a record shortened by a gap may run past the end while complete records follow it
        const std::size_t inner = findValid(pos + 1, n);
        if (inner != kNone && inner + slots_[d[inner + 2]].fmt->length <= n) {
          dropCutShort(pos, slot->fmt->name, len, inner);
          pos = inner;
          continue;
        }
        warn(pos, "truncated " + slot->fmt->name + " record at end of file, expected " + std::to_string(len) +
                      " bytes, " + std::to_string(left) + " left");
        skipped_ += left;
        break;
      }
      const std::size_t next = pos + len;
      if (next + 2 <= n && (d[next] != kHead1 || d[next + 1] != kHead2)) {
        // The record does not end where a record (or the file) starts: either junk follows it,
        // or a gap cut it short and the real next record starts inside its span.
        const std::size_t inner = findValid(pos + 1, next);
        if (inner != kNone) {
          dropCutShort(pos, slot->fmt->name, len, inner);
          pos = inner;
          continue;
        }
      }
      deliver(*slot, d + pos, pos, cb);
      pos = next;
    }
    for (const auto& s : slots_)
      if (s.fmt && s.undecodable_records > 0)
        warn(s.first_undecodable_offset, std::to_string(s.undecodable_records) + " record" +
                                             (s.undecodable_records == 1 ? "" : "s") + " of type " +
                                             std::to_string(s.fmt->id) + " '" + s.fmt->name +
                                             "' skipped (undecodable format: " + s.why_not + ")");
    if (suppressed_ > 0)
      warnings_.push_back("... " + std::to_string(suppressed_) + " more warnings not shown");
  }

  // ---- results ----
  std::size_t size() const { return file_.size(); }
  std::uint64_t records() const { return records_; }
  std::uint64_t bytesSkipped() const { return skipped_; }
  /// distinct message ids with a format at the end of the file (FMT itself included)
  std::size_t formatsDefined() const {
    std::size_t n = 0;
    for (const auto& s : slots_) n += s.fmt ? 1 : 0;
    return n;
  }
  std::vector<std::string>& warnings() { return warnings_; }
  const std::string& path() const { return path_; }

  std::string unitOf(const MessageFormat& f, std::size_t i) const;
  double multiplierOf(const MessageFormat& f, std::size_t i) const;

 private:
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);

  int charIndex(const MessageFormat& f, std::size_t i) const;
  void dropCutShort(std::size_t pos, const std::string& name, std::size_t len, std::size_t inner);
  void warn(std::size_t offset, const std::string& what);
  bool validStart(std::size_t p) const;
  std::size_t findValid(std::size_t from, std::size_t to) const;
  std::size_t resync(std::size_t pos, const std::string& why);

  template <class Callback>
  void deliver(FormatSlot& slot, const std::uint8_t* rec, std::size_t offset, const Callback& cb) {
    MessageFormat& f = *slot.fmt;
    if (!f.decodable) {
      if (slot.undecodable_records++ == 0) slot.first_undecodable_offset = offset;
      skipped_ += f.length;
      return;
    }
    if (f.id == kFmtId) {
      handleFmt(rec, offset);
      // deliver with the FMT format (slot 128 is never replaced)
      ++records_;
      cb(*slots_[kFmtId].fmt, rec, offset, time_s_);
      return;
    }
    slot.instance_locked = true;
    if (f.time_field >= 0) time_s_ = readNumber(f, rec, static_cast<std::size_t>(f.time_field)) * f.time_scale;
    switch (slot.role) {
      case FormatSlot::kFmtu: handleFmtu(f, rec); break;
      case FormatSlot::kUnit: handleUnit(f, rec); break;
      case FormatSlot::kMult: handleMult(f, rec); break;
      default: break;
    }
    ++records_;
    cb(f, rec, offset, time_s_);
  }

  static int fieldByName(const MessageFormat& f, const char* name);
  void handleFmt(const std::uint8_t* rec, std::size_t offset);
  void defineFormat(std::uint8_t type, std::uint16_t length, const std::string& name, const std::string& format,
                    const std::string& labels, std::size_t offset);
  static std::vector<std::string> splitLabels(const std::string& labels);
  static bool layoutFields(FormatSlot& s, const std::vector<std::string>& cols);
  static void pickTimeField(MessageFormat& f);
  static void pickInstanceField(MessageFormat& f);
  void handleFmtu(const MessageFormat& fu, const std::uint8_t* rec);
  void handleUnit(const MessageFormat& f, const std::uint8_t* rec);
  void handleMult(const MessageFormat& f, const std::uint8_t* rec);

  std::string path_;
  MappedFile file_;
  FormatSlot slots_[256];
  std::vector<std::unique_ptr<MessageFormat>> retired_;
  std::map<char, std::string> units_;
  std::map<char, double> mults_;
  std::vector<std::string> warnings_;
  std::size_t suppressed_ = 0;
  std::uint64_t records_ = 0;
  std::uint64_t skipped_ = 0;
  double time_s_ = kNaN;
};

}  // namespace rb::alog::dataflash::detail
