// Internal to the PX4 ULog reader (ulog*.cpp): the format's constants, little-endian value
// decoding, the buffered file reader and the message parser. Public interface: logs/ulog.hpp.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <unordered_map>
#include <vector>

#include "rotorbench/io/input_error.hpp"
#include "rotorbench/logs/ulog.hpp"

namespace rb::alog::ulog::detail {

constexpr std::uint8_t kMagic[7] = {0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35};  // "ULog" 01 12 35
constexpr std::uint8_t kSyncMagic[8] = {0x2F, 0x73, 0x13, 0x20, 0x25, 0x0C, 0xBB, 0x12};
constexpr std::size_t kHeaderSize = 16;
constexpr std::size_t kMsgHeader = 3;  // uint16 msg_size, uint8 msg_type
constexpr std::size_t kBlock = std::size_t(4) << 20;
constexpr std::uint64_t kMaxWarnings = 200;
constexpr int kMaxNesting = 16;

inline std::uint16_t rd16(const std::uint8_t* p) { return std::uint16_t(p[0] | (std::uint16_t(p[1]) << 8)); }
inline std::uint64_t rd64(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);  // little-endian host assumed (x86-64, ARM64), as the file
  return v;
}

template <typename T>
inline T rdT(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

inline double decode(const std::uint8_t* p, BaseType t) {
  switch (t) {
    case BaseType::Int8: return double(rdT<std::int8_t>(p));
    case BaseType::UInt8: return double(p[0]);
    case BaseType::Bool: return p[0] != 0 ? 1.0 : 0.0;
    case BaseType::Char: return double(rdT<std::int8_t>(p));
    case BaseType::Int16: return double(rdT<std::int16_t>(p));
    case BaseType::UInt16: return double(rdT<std::uint16_t>(p));
    case BaseType::Int32: return double(rdT<std::int32_t>(p));
    case BaseType::UInt32: return double(rdT<std::uint32_t>(p));
    case BaseType::Int64: return double(rdT<std::int64_t>(p));
    case BaseType::UInt64: return double(rdT<std::uint64_t>(p));
    case BaseType::Float: return double(rdT<float>(p));
    case BaseType::Double: return rdT<double>(p);
  }
  return 0.0;
}

/// Drops bytes that are not valid UTF-8 (pyulog decodes strings with errors='ignore').
std::string utf8Clean(const std::uint8_t* p, std::size_t n);
std::string hexBytes(const std::uint8_t* p, std::size_t n);
std::string typeLetter(std::uint8_t t);

/// Buffered sequential reader with a window large enough for any one message (<= 65535 + 3).
class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {
    f_ = std::fopen(path.c_str(), "rb");
    if (!f_) throw InputError(path, 0, "file", std::string("cannot open: ") + std::strerror(errno));
    if (std::fseek(f_, 0, SEEK_END) != 0) throw InputError(path, 0, "file", "cannot seek");
    const long sz = std::ftell(f_);
    if (sz < 0) throw InputError(path, 0, "file", "cannot tell size");
    size_ = std::uint64_t(sz);
    std::fseek(f_, 0, SEEK_SET);
    buf_.resize(std::min<std::uint64_t>(kBlock, std::max<std::uint64_t>(size_, 1)) + 70000);
  }
  ~Reader() {
    if (f_) std::fclose(f_);
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  std::uint64_t size() const { return size_; }
  std::uint64_t pos() const { return base_ + cur_; }
  std::uint64_t left() const { return size_ - pos(); }
  /// Pointer to n bytes at pos(), or nullptr if the file holds fewer.
  const std::uint8_t* need(std::size_t n) {
    if (len_ - cur_ >= n) return buf_.data() + cur_;
    refill(n);
    return len_ - cur_ >= n ? buf_.data() + cur_ : nullptr;
  }
  void skip(std::size_t n) {
    if (cur_ + n <= len_)
      cur_ += n;
    else
      seek(pos() + n);
  }
  void seek(std::uint64_t off) {
    base_ = std::min(off, size_);
    cur_ = len_ = 0;
    std::fseek(f_, long(base_), SEEK_SET);
    file_pos_ = base_;
  }

 private:
  void refill(std::size_t n) {
    const std::size_t rem = len_ - cur_;
    if (rem > 0 && cur_ > 0) std::memmove(buf_.data(), buf_.data() + cur_, rem);
    base_ += cur_;
    cur_ = 0;
    len_ = rem;
    if (buf_.size() < n) buf_.resize(n);
    if (file_pos_ != base_ + len_) {
      std::fseek(f_, long(base_ + len_), SEEK_SET);
      file_pos_ = base_ + len_;
    }
    while (len_ < buf_.size()) {
      const std::size_t got = std::fread(buf_.data() + len_, 1, buf_.size() - len_, f_);
      if (got == 0) break;
      len_ += got;
      file_pos_ += got;
    }
  }

  std::string path_;
  std::FILE* f_ = nullptr;
  std::uint64_t size_ = 0;
  std::vector<std::uint8_t> buf_;
  std::uint64_t base_ = 0;  // file offset of buf_[0]
  std::size_t cur_ = 0, len_ = 0;
  std::uint64_t file_pos_ = 0;
};

inline bool isKnownType(std::uint8_t t) {
  switch (t) {
    case 'B': case 'F': case 'I': case 'M': case 'P': case 'Q': case 'A': case 'R': case 'D':
    case 'L': case 'C': case 'S': case 'O':
      return true;
    default:
      return false;
  }
}
inline bool isDataSectionType(std::uint8_t t) {
  return t == 'A' || t == 'R' || t == 'D' || t == 'L' || t == 'C' || t == 'S' || t == 'O';
}

// The message parser: the file header, the definitions section, the data section and the
// recovery from damage, reporting to a Visitor.
class Parser {
 public:
  Parser(const std::string& path, Visitor& v) : path_(path), r_(path), v_(v), slot_(65536, -1), unknown_warned_(65536, 0) {}

  ParseSummary run();

 private:
  // Warnings and the file header (ulog_parser.cpp).
  void warn(std::uint64_t off, const std::string& what);
  void readHeader();

  // Damage recovery (ulog_parser.cpp).
  bool plausibleAt(std::size_t ahead, bool lenient = false);
  bool nextPlausible(std::size_t ahead, std::uint64_t limit);
  bool scan(std::uint64_t limit);
  void resync(std::uint64_t off, std::uint8_t type, std::uint16_t size, std::uint64_t limit, const char* where);
  bool truncatedOrDamaged(std::uint64_t off, std::uint8_t type, std::uint16_t size, const char* where);

  // Definitions section (ulog_parser.cpp).
  void readDefinitions();
  void flagBits(const std::uint8_t* p, std::size_t n, std::uint64_t off);
  void format(const std::uint8_t* p, std::size_t n, std::uint64_t off);
  bool keyValue(const std::uint8_t* p, std::size_t n, std::uint64_t off, KeyValue* kv, const char* what);
  void keyValueMessage(std::uint8_t type, const std::uint8_t* p, std::size_t n, std::uint64_t off, bool data_section);

  // Data section (ulog_data.cpp).
  bool flatten(const std::string& type_name, const std::string& prefix, int depth, std::uint32_t* offset,
               std::vector<FlatField>* out, std::string* err);
  void subscription(const std::uint8_t* p, std::size_t n, std::uint64_t off);
  void readData(std::uint64_t limit);
  void dataMessage(const std::uint8_t* p, std::uint16_t size, std::uint64_t off, std::uint64_t limit);
  void otherMessage(std::uint8_t type, const std::uint8_t* p, std::uint16_t size, std::uint64_t off,
                    std::uint64_t limit);
  void loggedString(std::uint8_t type, const std::uint8_t* p, std::uint16_t size, std::uint64_t off);

  std::string path_;
  Reader r_;
  Visitor& v_;
  ParseSummary s_;
  std::unordered_map<std::string, MessageFormat> formats_;
  std::vector<std::int32_t> slot_;  // msg_id -> index into s_.subscriptions
  std::vector<std::uint8_t> want_;
  std::vector<std::uint8_t> unknown_warned_;
  bool done_ = false;
  std::int32_t pending_id_ = -1;  // msg_id of the A message being checked (plausibleAt)
};

}  // namespace rb::alog::ulog::detail
