// Internal to the Betaflight blackbox reader (blackbox*.cpp): the format's predictor and
// encoding ids, the limits that recognise damage, the byte stream, the field decoders and the
// session decoder. Public interface: logs/blackbox.hpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "rotorbench/logs/blackbox.hpp"

namespace rb::alog::blackbox::detail {

// Field predictors (spec section "Field predictors").
enum Predictor : int {
  kPredZero = 0,
  kPredPrevious = 1,
  kPredStraightLine = 2,
  kPredAverage2 = 3,
  kPredMinThrottle = 4,
  kPredMotor0 = 5,
  kPredIncrement = 6,
  kPredHomeCoord = 7,
  kPred1500 = 8,
  kPredVbatRef = 9,
  kPredLastMainFrameTime = 10,
  kPredMinMotor = 11,
  kPredHomeCoord1 = 256,  // internal: second of a GPS_coord pair predicted from the home position
};

// Field encodings (spec section "Field encoders").
enum Encoding : int {
  kEncSignedVB = 0,
  kEncUnsignedVB = 1,
  kEncNeg14Bit = 3,
  kEncTag8_8SVB = 6,
  kEncTag2_3S32 = 7,
  kEncTag8_4S16 = 8,
  kEncNull = 9,
  kEncTag2_3SVariable = 10,
};

// Limits blackbox_decode applies to recognise a damaged frame (spec section "Log data corruption").
constexpr std::size_t kMaxFrameLength = 256;
constexpr std::int64_t kMaxTimeJumpUs = 10 * 1000000;
constexpr std::int64_t kMaxIterationJump = 500 * 10;
constexpr std::size_t kMaxHeaderLine = 1024;
constexpr std::size_t kMaxFields = 128;
constexpr std::size_t kMaxWarnings = 200;

inline bool isMarker(int c) {
  return c == 'I' || c == 'P' || c == 'S' || c == 'G' || c == 'H' || c == 'E';
}
// After damage the reader restarts only at a frame that does not depend on its predecessor.
inline bool isResyncMarker(int c) { return c == 'I' || c == 'S' || c == 'G' || c == 'H' || c == 'E'; }

// ---- Byte stream with blackbox_decode's end-of-data semantics: reading past the end returns
// EOF (-1) for a byte and 0 for a variable-length integer, and sets `eof`. ----
struct Stream {
  const std::uint8_t* data = nullptr;
  std::size_t pos = 0;
  std::size_t end = 0;
  bool eof = false;

  int readByte() {
    if (pos < end) return data[pos++];
    eof = true;
    return -1;
  }
  int peek() const { return pos < end ? data[pos] : -1; }

  // Spec "Unsigned variable byte": 7 bits per byte, least significant group first, high bit set on
  // every byte but the last; at most 5 bytes for 32 bits.
  std::uint32_t readUnsignedVB() {
    std::uint32_t result = 0;
    int shift = 0;
    for (int i = 0; i < 5; ++i) {
      const int c = readByte();
      if (c < 0) return 0;
      result |= static_cast<std::uint32_t>(c & 0x7F) << shift;
      if (c < 128) return result;
      shift += 7;
    }
    return 0;  // too long: blackbox_decode yields 0
  }
  // Spec "Signed variable byte": ZigZag then unsigned VB.
  std::int32_t readSignedVB() {
    const std::uint32_t u = readUnsignedVB();
    return static_cast<std::int32_t>((u >> 1) ^ (~(u & 1u) + 1u));
  }
};

// ---- Field encodings (blackbox_encoding.cpp) ----

std::int32_t signExtend(std::uint32_t v, int bits);
void readTag8_4S16v1(Stream& s, std::int64_t* v);
void readTag8_4S16v2(Stream& s, std::int64_t* v);
void readTag2_3S32(Stream& s, std::int64_t* v);
void readTag2_3SVariable(Stream& s, std::int64_t* v);
void readTag8_8SVB(Stream& s, std::int64_t* v, int count);

// ---- Session decoder ----

struct Decoder {
  const std::string& path;
  const std::vector<std::uint8_t>& buf;
  LogHeader hdr;
  DecodeStats local_stats;
  DecodeStats* stats = &local_stats;
  std::vector<std::string>* warnings = nullptr;
  std::size_t warnings_dropped = 0;

  // Main frame state (blackbox_decode's history ring of three frames).
  std::vector<std::int64_t> ring[3];
  int cur = 0;
  const std::int64_t* prev = nullptr;
  const std::int64_t* prev2 = nullptr;
  bool main_valid = false;
  std::uint32_t last_iter = std::numeric_limits<std::uint32_t>::max();  // -1: none yet
  std::int64_t last_time = -1;
  std::int64_t rollover = 0;
  std::int64_t last_skipped = 0;
  std::int64_t last_main_time_out = 0;  // for frames without their own time

  std::vector<std::int64_t> slow_tmp, gps_tmp, home_tmp, home_valid, out_tmp;
  bool have_home = false;

  int idx_motor0 = -1;
  int idx_gps_time = -1;
  int idx_home[2] = {-1, -1};

  Decoder(const std::string& p, const std::vector<std::uint8_t>& b) : path(p), buf(b) {}

  // Warnings and the session header (blackbox_header.cpp).
  void warn(const std::string& w);
  void parseHeader(std::uint64_t begin, std::uint64_t end);
  FrameDef* defFor(char k);
  void headerLine(const std::string& name, const std::string& value);
  static void normalise(FrameDef& d);
  void finishDefs();

  // Frames (blackbox_frames.cpp).
  bool shouldHaveFrame(std::int64_t index) const;
  std::int64_t predict(int predictor, int i, std::int64_t value, const std::int64_t* current,
                       const std::int64_t* p1, const std::int64_t* p2);

  bool unknown_reported = false;

  bool parseFrame(Stream& s, const FrameDef& d, std::int64_t* frame, const std::int64_t* p1,
                  const std::int64_t* p2, std::int64_t skipped);
  std::int64_t applyRollover(std::int64_t t);
  bool plausible(const std::int64_t* f) const;
  void invalidateMain();
  const std::int64_t* castOut(const FrameDef& d, const std::int64_t* f, int time_index);

  // Read position and the pending run of junk bytes of one run() over the frame data.
  struct RunState {
    Stream s;
    std::size_t junk_start = 0;
    std::size_t junk_len = 0;
  };

  // One frame from its kind byte up to where its body parse stopped.
  struct RawFrame {
    std::size_t start = 0;  // offset of the kind byte
    char kind = 0;
    bool known = true;      // a definition for the kind exists and the body parsed
    Event ev;               // E frames
    bool event_ok = true;   // E frames: a known event type
  };

  void run(const std::function<void(const FrameView&)>& on_frame,
           const std::function<void(const Event&)>& on_event);
  void flushJunk(RunState& rs);
  void resync(RunState& rs, std::size_t from);
  void skipJunk(RunState& rs, std::size_t frame_start);
  void parseBody(Stream& s, RawFrame& fr, bool main_time_ok);
  bool checkFrame(RunState& rs, const RawFrame& fr);
  void deliverFrame(RawFrame& fr, const std::function<void(const FrameView&)>& on_frame,
                    const std::function<void(const Event&)>& on_event);
  void completeMain(char kind, std::size_t offset,
                    const std::function<void(const FrameView&)>& on_frame);
  bool parseEvent(Stream& s, Event& ev);
};

}  // namespace rb::alog::blackbox::detail
