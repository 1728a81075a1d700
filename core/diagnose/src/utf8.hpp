#pragma once
// UTF-8 decoding and encoding shared by the diagnosis report's HTML and JSON writers.
#include <cstddef>
#include <string>

namespace rb::diag::detail {

// The code point at s[i] (advancing i); an invalid, overlong or surrogate sequence gives U+FFFD
// and consumes one byte.
inline constexpr char32_t kInvalid = 0xFFFFFFFF;

inline char32_t nextCodePoint(const std::string& s, std::size_t& i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = byte(i);
  const std::size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
  if (len == 1) {
    ++i;
    return c;
  }
  char32_t cp = len == 0 || i + len > s.size() ? kInvalid : c & (0x7Fu >> len);
  for (std::size_t k = 1; k < len && cp != kInvalid; ++k)
    cp = (byte(i + k) & 0xC0) != 0x80 ? kInvalid : (cp << 6) | (byte(i + k) & 0x3F);
  static constexpr char32_t kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
  if (cp == kInvalid || cp < kMin[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
    ++i;
    return U'\uFFFD';
  }
  i += len;
  return cp;
}

inline void appendUtf8(std::string& out, char32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

}  // namespace rb::diag::detail
