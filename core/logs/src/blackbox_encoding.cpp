// Betaflight blackbox field encodings (spec section "Field encoders"): the variable-byte and
// tagged group encodings that the session decoder reads field values with.
#include "blackbox_internal.hpp"

namespace rb::alog::blackbox::detail {

std::int32_t signExtend(std::uint32_t v, int bits) {
  const std::uint32_t m = 1u << (bits - 1);
  v &= (bits == 32) ? 0xFFFFFFFFu : ((1u << bits) - 1u);
  return static_cast<std::int32_t>((v ^ m) - m);
}

// Spec "Tagged 8_4S16": a tag byte of four 2-bit selectors (field 0 in the low bits): 0 zero,
// 1 a 4-bit, 2 an 8-bit, 3 a 16-bit signed value.
void readTag8_4S16v1(Stream& s, std::int64_t* v) {
  // Data version 1: a 4-bit selector takes a whole byte holding this value (low nibble) and the
  // next one (high nibble); 16-bit values little-endian.
  unsigned sel = static_cast<unsigned>(s.readByte()) & 0xFFu;
  for (int i = 0; i < 4; ++i, sel >>= 2) {
    switch (sel & 3u) {
      case 0:
        v[i] = 0;
        break;
      case 1: {
        const unsigned c = static_cast<unsigned>(s.readByte()) & 0xFFu;
        v[i] = signExtend(c & 0x0F, 4);
        ++i;
        sel >>= 2;
        if (i < 4) v[i] = signExtend(c >> 4, 4);
        break;
      }
      case 2:
        v[i] = static_cast<std::int8_t>(s.readByte() & 0xFF);
        break;
      default: {
        const unsigned a = static_cast<unsigned>(s.readByte()) & 0xFFu;
        const unsigned b = static_cast<unsigned>(s.readByte()) & 0xFFu;
        v[i] = static_cast<std::int16_t>(a | (b << 8));
        break;
      }
    }
  }
}

void readTag8_4S16v2(Stream& s, std::int64_t* v) {
  // Data version 2: values are packed nibble by nibble, most significant nibble first, so a
  // value may straddle bytes; 16-bit values big-endian.
  unsigned sel = static_cast<unsigned>(s.readByte()) & 0xFFu;
  bool aligned = true;
  unsigned buffer = 0;
  for (int i = 0; i < 4; ++i, sel >>= 2) {
    switch (sel & 3u) {
      case 0:
        v[i] = 0;
        break;
      case 1:
        if (aligned) {
          buffer = static_cast<unsigned>(s.readByte()) & 0xFFu;
          v[i] = signExtend(buffer >> 4, 4);
        } else {
          v[i] = signExtend(buffer & 0x0F, 4);
        }
        aligned = !aligned;
        break;
      case 2:
        if (aligned) {
          v[i] = static_cast<std::int8_t>(s.readByte() & 0xFF);
        } else {
          const unsigned hi = (buffer & 0x0F) << 4;
          buffer = static_cast<unsigned>(s.readByte()) & 0xFFu;
          v[i] = static_cast<std::int8_t>(static_cast<std::uint8_t>(hi | (buffer >> 4)));
        }
        break;
      default:
        if (aligned) {
          const unsigned a = static_cast<unsigned>(s.readByte()) & 0xFFu;
          const unsigned b = static_cast<unsigned>(s.readByte()) & 0xFFu;
          v[i] = static_cast<std::int16_t>(static_cast<std::uint16_t>((a << 8) | b));
        } else {
          const unsigned a = static_cast<unsigned>(s.readByte()) & 0xFFu;
          const unsigned b = static_cast<unsigned>(s.readByte()) & 0xFFu;
          v[i] = static_cast<std::int16_t>(
              static_cast<std::uint16_t>(((buffer & 0x0F) << 12) | (a << 4) | (b >> 4)));
          buffer = b;
        }
        break;
    }
  }
}

namespace {

// Layouts shared by Tag2_3S32 and Tag2_3SVariable: 0 = three 2-bit fields in the lead byte;
// 3 = a 2-bit width selector per field (8/16/24/32 bits), little-endian.
void readTag2Layout0(unsigned lead, std::int64_t* v) {
  v[0] = signExtend((lead >> 4) & 3u, 2);
  v[1] = signExtend((lead >> 2) & 3u, 2);
  v[2] = signExtend(lead & 3u, 2);
}

void readTag2Layout3(Stream& s, unsigned lead, std::int64_t* v) {
  unsigned sel = lead & 0x3F;
  for (int i = 0; i < 3; ++i, sel >>= 2) {
    const int bytes = static_cast<int>(sel & 3u) + 1;
    std::uint32_t x = 0;
    for (int k = 0; k < bytes; ++k) x |= (static_cast<std::uint32_t>(s.readByte()) & 0xFFu) << (8 * k);
    v[i] = signExtend(x, 8 * bytes);
  }
}

}  // namespace

// Spec "Tagged 2_3S32": the top two bits of the lead byte choose the layout of three values.
void readTag2_3S32(Stream& s, std::int64_t* v) {
  const unsigned lead = static_cast<unsigned>(s.readByte()) & 0xFFu;
  switch (lead >> 6) {
    case 0: readTag2Layout0(lead, v); break;
    case 1: {  // three 4-bit fields: lead low nibble, then one byte (high, low nibble)
      v[0] = signExtend(lead & 0x0F, 4);
      const unsigned b = static_cast<unsigned>(s.readByte()) & 0xFFu;
      v[1] = signExtend(b >> 4, 4);
      v[2] = signExtend(b & 0x0F, 4);
      break;
    }
    case 2: {  // three 6-bit fields: lead low 6 bits, then one byte each
      v[0] = signExtend(lead & 0x3F, 6);
      v[1] = signExtend(static_cast<unsigned>(s.readByte()) & 0x3Fu, 6);
      v[2] = signExtend(static_cast<unsigned>(s.readByte()) & 0x3Fu, 6);
      break;
    }
    default: readTag2Layout3(s, lead, v); break;
  }
}

// Tag2_3SVariable (encoding 10, Betaflight 4.3+): like Tag2_3S32 with denser packings
// (2/2/2, 5/5/4, 8/7/7 bits) for layouts 0..2.
void readTag2_3SVariable(Stream& s, std::int64_t* v) {
  const unsigned lead = static_cast<unsigned>(s.readByte()) & 0xFFu;
  switch (lead >> 6) {
    case 0: readTag2Layout0(lead, v); break;
    case 1: {
      v[0] = signExtend((lead & 0x3E) >> 1, 5);
      const unsigned b1 = static_cast<unsigned>(s.readByte()) & 0xFFu;
      v[1] = signExtend(((lead & 0x01) << 4) | ((b1 & 0xF0) >> 4), 5);
      v[2] = signExtend(b1 & 0x0F, 4);
      break;
    }
    case 2: {
      const unsigned b1 = static_cast<unsigned>(s.readByte()) & 0xFFu;
      v[0] = signExtend(((lead & 0x3F) << 2) | ((b1 & 0xC0) >> 6), 8);
      const unsigned b2 = static_cast<unsigned>(s.readByte()) & 0xFFu;
      v[1] = signExtend(((b1 & 0x3F) << 1) | ((b2 & 0x80) >> 7), 7);
      v[2] = signExtend(b2 & 0x7F, 7);
      break;
    }
    default: readTag2Layout3(s, lead, v); break;
  }
}

// Spec "Tagged 8_8SVB": up to 8 consecutive fields; a header byte flags which are non-zero, each
// non-zero one follows as a signed VB. A group of one has no header byte.
void readTag8_8SVB(Stream& s, std::int64_t* v, int count) {
  if (count == 1) {
    v[0] = s.readSignedVB();
    return;
  }
  unsigned header = static_cast<unsigned>(s.readByte()) & 0xFFu;
  for (int i = 0; i < count; ++i, header >>= 1) v[i] = (header & 1u) ? s.readSignedVB() : 0;
}

}  // namespace rb::alog::blackbox::detail
