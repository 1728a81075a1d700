// PX4 ULog message parser, first part: the file header (spec "File Header"), the definitions
// section (flag bits, formats, info and parameter messages) and the recovery from damaged
// message headers. The data section is in ulog_data.cpp.
#include <charconv>
#include <cerrno>

#include "ulog_internal.hpp"

namespace rb::alog::ulog::detail {
namespace {

template <typename T>
std::string shortest(T v) {
  char b[64];
  auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

}  // namespace

std::string utf8Clean(const std::uint8_t* p, std::size_t n) {
  std::string s;
  s.reserve(n);
  std::size_t i = 0;
  while (i < n) {
    const std::uint8_t c = p[i];
    std::size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    bool ok = len > 0 && i + len <= n;
    for (std::size_t k = 1; ok && k < len; ++k) ok = (p[i + k] & 0xC0) == 0x80;
    if (ok && len == 2 && c < 0xC2) ok = false;  // overlong
    if (ok) {
      s.append(reinterpret_cast<const char*>(p + i), len);
      i += len;
    } else {
      ++i;
    }
  }
  return s;
}

std::string hexBytes(const std::uint8_t* p, std::size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  s.reserve(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    s.push_back(d[p[i] >> 4]);
    s.push_back(d[p[i] & 15]);
  }
  return s;
}

std::string typeLetter(std::uint8_t t) {
  char b[32];
  if (t >= 0x20 && t < 0x7f)
    std::snprintf(b, sizeof b, "'%c' (0x%02x)", char(t), unsigned(t));
  else
    std::snprintf(b, sizeof b, "0x%02x", unsigned(t));
  return b;
}

ParseSummary Parser::run() {
  s_.size_bytes = r_.size();
  readHeader();
  s_.last_timestamp_us = s_.header.timestamp_us;
  readDefinitions();
  s_.data_section_offset = r_.pos();
  if (!done_) {
    // Spec "Flag bits": DATA_APPENDED; appended_offsets are file offsets where appended data
    // starts (0 = unused). As pyulog: read up to each offset, then jump to it.
    if (s_.flags.dataAppended()) {
      std::uint64_t prev = r_.pos();
      for (std::uint64_t off : s_.flags.appended_offsets) {
        if (off == 0) break;
        if (off < prev || off > r_.size()) {
          warn(off, "appended offset " + std::to_string(off) + " out of order or beyond the file, ignored");
          continue;
        }
        readData(off);
        r_.seek(off);
        prev = off;
      }
    }
    readData(r_.size());
  }
  if (s_.warning_count > kMaxWarnings)
    v_.onWarning(std::to_string(s_.warning_count) + " warnings in total, only the first " +
                 std::to_string(kMaxWarnings) + " listed");
  return std::move(s_);
}

void Parser::warn(std::uint64_t off, const std::string& what) {
  ++s_.warning_count;
  if (s_.warning_count <= kMaxWarnings) v_.onWarning("offset " + std::to_string(off) + ": " + what);
}

// Spec "File Header": 16 bytes.
void Parser::readHeader() {
  if (r_.size() == 0) throw InputError(path_, 0, "header", "empty file, not a ULog");
  const std::uint8_t* h = r_.need(kHeaderSize);
  if (!h || std::memcmp(h, kMagic, 7) != 0) {
    if (h == nullptr) {
      const std::uint8_t* partial = r_.need(std::size_t(r_.size()));
      if (partial && std::memcmp(partial, kMagic, std::min<std::size_t>(7, r_.size())) == 0)
        throw InputError(path_, 0, "header",
                         "truncated ULog header: 16 bytes expected, " + std::to_string(r_.size()) + " in file");
    }
    throw InputError(path_, 0, "header", "not a ULog file (magic \"ULog\\x01\\x12\\x35\" expected)");
  }
  s_.header.version = h[7];
  s_.header.timestamp_us = rd64(h + 8);
  r_.skip(kHeaderSize);
  if (s_.header.version > 1) warn(7, "ULog version " + std::to_string(s_.header.version) + " newer than 1, reading it as 1");
  v_.onHeader(s_.header);
}

/// Does a believable message header start `ahead` bytes past the reader position? Only used
/// to tell damage from data; the checks are the message layouts of the spec.
/// lenient (the message after a good one): also an unknown upper-case type of sane size (spec:
/// skipped by its size), a message cut by the end of the file, a D for the msg_id that the
/// current A message declares.
bool Parser::plausibleAt(std::size_t ahead, bool lenient) {
  const std::uint64_t left = r_.left();
  if (left < ahead + kMsgHeader) return lenient;  // the file ends inside the next header
  const std::uint8_t* h = r_.need(std::size_t(std::min<std::uint64_t>(left, ahead + 6)));
  if (!h) return false;
  h += ahead;
  const std::uint16_t size = rd16(h);
  const std::uint8_t type = h[2];
  if (ahead + kMsgHeader + size > left) return lenient && isKnownType(type);
  switch (type) {
    case 'D': {
      if (size < 2) return false;
      const std::uint16_t id = rd16(h + 3);
      if (lenient && std::int32_t(id) == pending_id_) return true;
      const std::int32_t si = slot_[id];
      if (si < 0) return false;
      const Subscription& sub = s_.subscriptions[std::size_t(si)];
      return !sub.valid || (size - 2u >= sub.size_min && size - 2u <= sub.size_full);
    }
    case 'A': return size > 3 && size < 300;
    case 'R': case 'O': return size == 2;
    case 'S': return size == 8;
    case 'L': return size >= 9 && size < 2000 && h[3] >= '0' && h[3] <= '7';
    case 'C': return size >= 11 && size < 2000 && h[3] >= '0' && h[3] <= '7';
    case 'I': case 'P': return size >= 2 && h[3] > 0 && 1u + h[3] <= size;
    case 'M': case 'Q': return size >= 3 && h[4] > 0 && 2u + h[4] <= size;
    case 'F': return size >= 3;
    case 'B': return false;
    default: return lenient && type >= 'A' && type <= 'Z' && size > 0 && size <= 10000;
  }
}

/// The message after the current one (which is `ahead` bytes long) is believable, or the current
/// one ends exactly at the limit or the end of the file.
bool Parser::nextPlausible(std::size_t ahead, std::uint64_t limit) {
  const std::uint64_t next = r_.pos() + ahead;
  return next == limit || next == r_.size() || plausibleAt(ahead, true);
}

/// Scans forward from the reader position + 1 for a sync sequence (spec "Synchronization
/// message": a point to resume after corruption) or two consecutive believable messages, not
/// beyond limit. True if found (reader there), false if not (reader at limit).
bool Parser::scan(std::uint64_t limit) {
  r_.skip(1);
  while (r_.pos() < limit) {
    const std::uint8_t* p = r_.need(8);
    if (p && r_.pos() + 8 <= limit && std::memcmp(p, kSyncMagic, 8) == 0) {
      r_.skip(8);
      ++s_.sync_count;
      return true;
    }
    if (plausibleAt(0) && nextPlausible(kMsgHeader + rd16(r_.need(2)), limit)) return true;
    r_.skip(1);
  }
  if (r_.pos() != limit) r_.seek(limit);
  return false;
}

/// Reader at a damaged message header at `off`: skips to the next believable message; one
/// warning for the whole damaged region.
void Parser::resync(std::uint64_t off, std::uint8_t type, std::uint16_t size, std::uint64_t limit, const char* where) {
  const bool found = scan(limit);
  warn(off, std::string("corrupt message header in ") + where + " (type " + typeLetter(type) + ", size " +
                std::to_string(size) + "): skipped " + std::to_string(r_.pos() - off) + " bytes " +
                (found ? "to the next message at offset " + std::to_string(r_.pos()) : std::string("to the end")));
}

/// A message at `off` extends beyond the end of the file: either the file is cut inside it
/// (the usual case: nothing believable follows) or its header is damaged.
/// Returns true if parsing can go on (damage skipped), false at a truncation.
bool Parser::truncatedOrDamaged(std::uint64_t off, std::uint8_t type, std::uint16_t size, const char* where) {
  if (scan(r_.size())) {
    warn(off, std::string("corrupt message header in ") + where + " (type " + typeLetter(type) + ", size " +
                  std::to_string(size) + ", beyond the end of the file): skipped " + std::to_string(r_.pos() - off) +
                  " bytes to the next message at offset " + std::to_string(r_.pos()));
    return true;
  }
  warn(off, std::string("truncated ") + (isKnownType(type) ? std::string(1, char(type)) + " " : std::string()) +
                "message " + (std::strcmp(where, "the data") == 0 ? "at the end of the file" : "in the definitions") +
                ", expected " + std::to_string(kMsgHeader + size) + " bytes, " + std::to_string(r_.size() - off) + " left");
  s_.truncated = true;
  return false;
}

// Spec "Definitions Section".
void Parser::readDefinitions() {
  bool first = true;
  for (;;) {
    const std::uint64_t off = r_.pos();
    const std::uint8_t* h = r_.need(kMsgHeader);
    if (!h) {
      if (r_.left() > 0) {
        warn(off, "truncated message header in the definitions, 3 bytes expected, " + std::to_string(r_.left()) + " left");
        s_.truncated = true;
      } else {
        warn(off, "the file ends in the definitions, no data section");
      }
      done_ = true;
      return;
    }
    const std::uint16_t size = rd16(h);
    const std::uint8_t type = h[2];
    if (isDataSectionType(type)) return;  // first A (or any data message) ends the definitions
    if (off + kMsgHeader + size > r_.size()) {
      if (!truncatedOrDamaged(off, type, size, "the definitions")) {
        done_ = true;
        return;
      }
      first = false;
      continue;
    }
    const bool sane = isKnownType(type) || (type >= 'A' && type <= 'Z' && size > 0 && size <= 10000);
    if (!sane || !nextPlausible(kMsgHeader + size, r_.size())) {
      resync(off, type, size, r_.size(), "the definitions");
      first = false;
      continue;
    }
    const std::uint8_t* p = r_.need(kMsgHeader + size) + kMsgHeader;
    if (type == 'B') {
      if (first && off == kHeaderSize)
        flagBits(p, size, off);
      else
        warn(off, "flag bits message not first in the file, ignored");
    } else if (type == 'F') {
      format(p, size, off);
    } else if (type == 'I' || type == 'M' || type == 'P' || type == 'Q') {
      keyValueMessage(type, p, size, off, false);
    } else {
      // Spec "Definitions Section": unknown messages are skipped by their size.
      warn(off, "unknown message type " + typeLetter(type) + " in the definitions, " + std::to_string(size) + " bytes skipped");
    }
    r_.skip(kMsgHeader + size);
    first = false;
  }
}

// Spec "Flag Bits Message": uint8 compat_flags[8], uint8 incompat_flags[8], uint64 appended_offsets[3].
void Parser::flagBits(const std::uint8_t* p, std::size_t n, std::uint64_t off) {
  if (n < 40) {
    warn(off, "flag bits message too short, 40 bytes expected, " + std::to_string(n) + " found; ignored");
    return;
  }
  std::memcpy(s_.flags.compat.data(), p, 8);
  std::memcpy(s_.flags.incompat.data(), p + 8, 8);
  for (int i = 0; i < 3; ++i) s_.flags.appended_offsets[std::size_t(i)] = rd64(p + 16 + 8 * i);
  // Spec: a parser that finds incompat bits it does not know must not parse the log.
  bool unknown = (s_.flags.incompat[0] & ~1u) != 0;
  for (int i = 1; i < 8; ++i) unknown = unknown || s_.flags.incompat[std::size_t(i)] != 0;
  if (unknown)
    throw InputError(path_, long(off), "flag bits",
                     "unknown incompatible flag bits set (" + hexBytes(s_.flags.incompat.data(), 8) + "): cannot read this log");
  v_.onFlagBits(s_.flags);
}

// Spec "Format Definition": "message_name:field0;field1;...", field "type[n] name".
void Parser::format(const std::uint8_t* p, std::size_t n, std::uint64_t off) {
  const std::string s(reinterpret_cast<const char*>(p), n);
  const std::size_t colon = s.find(':');
  if (colon == std::string::npos || colon == 0) {
    warn(off, "format message without \"name:\" prefix, skipped");
    return;
  }
  MessageFormat f;
  f.name = s.substr(0, colon);
  f.offset = off;
  std::size_t i = colon + 1;
  while (i < s.size()) {
    std::size_t e = s.find(';', i);
    if (e == std::string::npos) e = s.size();
    const std::string item = s.substr(i, e - i);
    i = e + 1;
    if (item.empty()) continue;
    const std::size_t sp = item.find(' ');
    if (sp == std::string::npos || sp == 0 || sp + 1 >= item.size()) {
      warn(off, "format '" + f.name + "': field \"" + item + "\" is not \"type name\", format skipped");
      return;
    }
    FormatField ff;
    std::string type = item.substr(0, sp);
    ff.name = item.substr(sp + 1);
    const std::size_t lb = type.find('[');
    if (lb != std::string::npos) {
      const std::size_t rbk = type.find(']', lb);
      int a = 0;
      auto res = rbk == std::string::npos ? std::from_chars_result{nullptr, std::errc::invalid_argument}
                                          : std::from_chars(type.data() + lb + 1, type.data() + rbk, a);
      if (rbk == std::string::npos || res.ec != std::errc() || res.ptr != type.data() + rbk || a < 1 || a > 65535) {
        warn(off, "format '" + f.name + "': bad array size in \"" + item + "\", format skipped");
        return;
      }
      ff.array_size = a;
      type = type.substr(0, lb);
    }
    ff.type = type;
    f.fields.push_back(std::move(ff));
  }
  v_.onFormat(f);
  formats_[f.name] = std::move(f);
}

// Spec "Information Message" etc.: uint8 key_len, char key[key_len] ("type name"), value.
bool Parser::keyValue(const std::uint8_t* p, std::size_t n, std::uint64_t off, KeyValue* kv, const char* what) {
  if (n < 1 || std::size_t(p[0]) + 1 > n) {
    warn(off, std::string(what) + " message: key length beyond the message, skipped");
    return false;
  }
  const std::size_t klen = p[0];
  const std::string tk(reinterpret_cast<const char*>(p + 1), klen);
  const std::size_t sp = tk.find(' ');
  if (sp == std::string::npos || sp == 0) {
    warn(off, std::string(what) + " message: key \"" + tk + "\" is not \"type name\", skipped");
    return false;
  }
  kv->type = tk.substr(0, sp);
  kv->key = tk.substr(sp + 1);
  kv->offset = off;
  const std::uint8_t* v = p + 1 + klen;
  const std::size_t vn = n - 1 - klen;
  BaseType bt;
  if (kv->type.rfind("char[", 0) == 0) {
    kv->is_string = true;
    kv->text = utf8Clean(v, vn);
  } else if (parseBaseType(kv->type, &bt)) {
    if (vn != std::size_t(baseTypeSize(bt))) {
      warn(off, std::string(what) + " '" + kv->key + "': " + kv->type + " value of " + std::to_string(vn) + " bytes, skipped");
      return false;
    }
    kv->number = decode(v, bt);
    kv->is_float = bt == BaseType::Float || bt == BaseType::Double;
    if (bt == BaseType::Float) {
      kv->text = shortest(rdT<float>(v));
    } else if (bt == BaseType::Double) {
      kv->text = shortest(rdT<double>(v));
    } else if (bt == BaseType::UInt64) {
      kv->integer = std::int64_t(rd64(v));
      kv->text = std::to_string(rd64(v));
    } else {
      kv->integer = std::int64_t(kv->number);
      kv->text = std::to_string(kv->integer);
    }
  } else {
    kv->text = hexBytes(v, vn);  // arrays and other types: raw bytes
  }
  return true;
}

void Parser::keyValueMessage(std::uint8_t type, const std::uint8_t* p, std::size_t n, std::uint64_t off, bool data_section) {
  KeyValue kv;
  if (type == 'I') {
    if (keyValue(p, n, off, &kv, "info")) v_.onInfo(kv);
  } else if (type == 'M') {
    // Spec "Multi Information Message": uint8 is_continued, then as I.
    if (n < 1) {
      warn(off, "multi info message empty, skipped");
      return;
    }
    if (keyValue(p + 1, n - 1, off, &kv, "multi info")) v_.onInfoMultiple(kv, p[0] != 0);
  } else if (type == 'P') {
    if (keyValue(p, n, off, &kv, "parameter")) v_.onParameter(kv, data_section, s_.last_timestamp_us);
  } else if (type == 'Q') {
    // Spec "Default Parameter Message": uint8 default_types, then as P.
    if (n < 1) {
      warn(off, "default parameter message empty, skipped");
      return;
    }
    if (keyValue(p + 1, n - 1, off, &kv, "default parameter")) v_.onDefaultParameter(kv, p[0]);
  }
}

}  // namespace rb::alog::ulog::detail
