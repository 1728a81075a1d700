// Betaflight blackbox frame decoding ("Blackbox logging internals", sections "Frame encoding",
// "Field predictors", "Event frames" and "Log data corruption"): the frame loop with its
// damage handling, the predictors over the main frames' history, and event frames.
#include <algorithm>
#include <cstdio>
#include <cstring>

#include "blackbox_internal.hpp"

namespace rb::alog::blackbox::detail {
namespace {

std::string hex2(unsigned v) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%02x", v & 0xFFu);
  return b;
}

}  // namespace

bool Decoder::shouldHaveFrame(std::int64_t index) const {
  return ((index % hdr.i_interval) + hdr.p_num - 1) % hdr.p_denom < hdr.p_num;
}

std::int64_t Decoder::predict(int predictor, int i, std::int64_t value, const std::int64_t* current,
                              const std::int64_t* p1, const std::int64_t* p2) {
  switch (predictor) {
    case kPredZero:
      return value;
    case kPredMinThrottle:
      return value + hdr.minthrottle;
    case kPred1500:
      return value + 1500;
    case kPredMotor0:
      return idx_motor0 >= 0 && idx_motor0 < i ? value + current[idx_motor0] : value;
    case kPredVbatRef:
      return value + hdr.vbatref;
    case kPredPrevious:
      return p1 ? value + p1[i] : value;
    case kPredStraightLine:
      return p1 ? value + 2 * p1[i] - (p2 ? p2[i] : p1[i]) : value;
    case kPredAverage2:
      return p1 ? value + (p1[i] + (p2 ? p2[i] : p1[i])) / 2 : value;
    case kPredHomeCoord:
      return (have_home && idx_home[0] >= 0) ? value + home_valid[idx_home[0]] : value;
    case kPredHomeCoord1:
      return (have_home && idx_home[1] >= 0) ? value + home_valid[idx_home[1]] : value;
    case kPredLastMainFrameTime:
      return prev ? value + prev[1] : value;
    case kPredMinMotor:
      return value + hdr.motor_low;
    default:
      return value;  // unknown predictor: reported once in parseFrame
  }
}

// Decodes the fields of one frame into `frame` (spec "Frame encoding"). Returns false if the
// definition uses an encoding this reader does not know (the frame cannot be delimited).
bool Decoder::parseFrame(Stream& s, const FrameDef& d, std::int64_t* frame, const std::int64_t* p1,
                         const std::int64_t* p2, std::int64_t skipped) {
  const int n = static_cast<int>(d.names.size());
  std::int64_t values[8];
  int i = 0;
  while (i < n) {
    if (d.predictor[i] == kPredIncrement) {
      frame[i] = skipped + 1 + (p1 ? p1[i] : 0);
      ++i;
      continue;
    }
    const int enc = d.encoding[i];
    int group = 0;
    switch (enc) {
      case kEncSignedVB:
        values[0] = s.readSignedVB();
        group = -1;
        break;
      case kEncUnsignedVB:
        values[0] = s.readUnsignedVB();
        group = -1;
        break;
      case kEncNeg14Bit: {
        const std::uint16_t w = static_cast<std::uint16_t>(s.readUnsignedVB());
        values[0] = -static_cast<std::int64_t>(signExtend(w, 14));
        group = -1;
        break;
      }
      case kEncNull:
        values[0] = 0;
        group = -1;
        break;
      case kEncTag8_4S16:
        if (hdr.data_version < 2)
          readTag8_4S16v1(s, values);
        else
          readTag8_4S16v2(s, values);
        group = 4;
        break;
      case kEncTag2_3S32:
        readTag2_3S32(s, values);
        group = 3;
        break;
      case kEncTag2_3SVariable:
        readTag2_3SVariable(s, values);
        group = 3;
        break;
      case kEncTag8_8SVB: {
        int j = i + 1;
        while (j < i + 8 && j < n && d.encoding[j] == kEncTag8_8SVB) ++j;
        group = j - i;
        readTag8_8SVB(s, values, group);
        break;
      }
      default:
        if (!unknown_reported) {
          warn("field '" + d.names[i] + "': unsupported encoding " + std::to_string(enc));
          unknown_reported = true;
        }
        return false;
    }
    if (group < 0) {
      std::int64_t v = predict(d.predictor[i], i, values[0], frame, p1, p2);
      // Single-value encodings are 32-bit quantities.
      v = d.is_signed[i] ? static_cast<std::int64_t>(static_cast<std::int32_t>(v))
                         : static_cast<std::int64_t>(static_cast<std::uint32_t>(v));
      frame[i] = v;
      ++i;
    } else {
      for (int j = 0; j < group && i < n; ++j, ++i)
        frame[i] = predict(d.predictor[i], i, values[j], frame, p1, p2);
    }
  }
  return true;
}

std::int64_t Decoder::applyRollover(std::int64_t t) {
  if (last_time != -1) {
    const std::uint32_t a = static_cast<std::uint32_t>(t);
    const std::uint32_t b = static_cast<std::uint32_t>(last_time);
    if (a < b && static_cast<std::uint32_t>(a - b) < static_cast<std::uint32_t>(kMaxTimeJumpUs))
      rollover += 0x100000000LL;
  }
  return static_cast<std::int64_t>(static_cast<std::uint32_t>(t)) + rollover;
}

bool Decoder::plausible(const std::int64_t* f) const {
  const std::uint32_t it = static_cast<std::uint32_t>(f[0]);
  return it >= last_iter &&
         static_cast<std::int64_t>(it) <
             static_cast<std::int64_t>(last_iter) + kMaxIterationJump &&
         f[1] >= last_time && f[1] < last_time + kMaxTimeJumpUs;
}

void Decoder::invalidateMain() {
  main_valid = false;
  prev = prev2 = nullptr;
}

// Output copy: 32-bit cast per signedness, time fields kept 64-bit.
const std::int64_t* Decoder::castOut(const FrameDef& d, const std::int64_t* f, int time_index) {
  const std::size_t n = d.names.size();
  if (out_tmp.size() < n) out_tmp.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (static_cast<int>(i) == time_index)
      out_tmp[i] = f[i];
    else
      out_tmp[i] = d.is_signed[i] ? static_cast<std::int32_t>(f[i])
                                  : static_cast<std::int64_t>(static_cast<std::uint32_t>(f[i]));
  }
  return out_tmp.data();
}

// Decodes the frames of the session (kind byte, then the body its definition describes), calling
// on_frame / on_event per complete frame; damage is reported, skipped and resynchronised over.
void Decoder::run(const std::function<void(const FrameView&)>& on_frame,
                  const std::function<void(const Event&)>& on_event) {
  RunState rs;
  Stream& s = rs.s;
  s.data = buf.data();
  s.pos = static_cast<std::size_t>(hdr.data_offset);
  s.end = static_cast<std::size_t>(hdr.end_offset);
  const bool main_time_ok = hdr.main.names.size() >= 2;

  while (s.pos < s.end) {
    const std::size_t frame_start = s.pos;
    const int c = s.data[s.pos];
    if (!isMarker(c)) {
      skipJunk(rs, frame_start);
      continue;
    }
    flushJunk(rs);
    s.pos++;
    s.eof = false;
    RawFrame fr;
    fr.start = frame_start;
    fr.kind = static_cast<char>(c);
    fr.ev.time_us = -1;  // set by events that carry their own time
    parseBody(s, fr, main_time_ok);
    if (!checkFrame(rs, fr)) continue;
    deliverFrame(fr, on_frame, on_event);
  }
  flushJunk(rs);
  if (warnings_dropped && warnings)
    warnings->push_back(std::to_string(warnings_dropped) + " more warnings not shown");
}

// Reports the pending run of junk bytes, if any.
void Decoder::flushJunk(RunState& rs) {
  if (rs.junk_len) {
    warn(
        "offset " + std::to_string(rs.junk_start) + ": " + std::to_string(rs.junk_len) +
        " byte(s) that start no frame skipped (expected a frame kind byte I, P, S, G, H or E)");
    stats->junk_bytes += rs.junk_len;
    rs.junk_len = 0;
  }
}

// After damage: skip to the next byte that can start a self-contained frame.
void Decoder::resync(RunState& rs, std::size_t from) {
  Stream& s = rs.s;
  std::size_t p = from;
  while (p < s.end && !isResyncMarker(s.data[p])) ++p;
  stats->junk_bytes += p - from;
  s.pos = p;
}

// A byte that starts no frame: something was lost here, so the main stream can no longer be
// predicted. Adds it and what follows up to the next resync marker to the junk run.
void Decoder::skipJunk(RunState& rs, std::size_t frame_start) {
  Stream& s = rs.s;
  if (!rs.junk_len) rs.junk_start = frame_start;
  ++rs.junk_len;
  invalidateMain();
  std::size_t p = frame_start + 1;
  while (p < s.end && !isResyncMarker(s.data[p])) {
    ++p;
    ++rs.junk_len;
  }
  s.pos = p;
}

// Parses the body of frame fr (s is just past its kind byte) with its kind's definition;
// fr.known false if there is none or the parse fails.
void Decoder::parseBody(Stream& s, RawFrame& fr, bool main_time_ok) {
  std::int64_t* target = nullptr;
  switch (fr.kind) {
    case 'I':
      target = ring[cur].data();
      if (!main_time_ok || !parseFrame(s, hdr.main, target, prev, nullptr, 0)) fr.known = false;
      break;
    case 'P': {
      target = ring[cur].data();
      // Frames skipped on purpose by the P-frame sampling since the last main frame.
      std::int64_t skipped = 0;
      if (last_iter != std::numeric_limits<std::uint32_t>::max()) {
        for (std::int64_t k = static_cast<std::int64_t>(last_iter) + 1;
             !shouldHaveFrame(k) && skipped < hdr.i_interval; ++k)
          ++skipped;
      }
      last_skipped = skipped;
      if (!main_time_ok || !parseFrame(s, hdr.inter, target, prev, prev2, skipped))
        fr.known = false;
      break;
    }
    case 'S':
      if (hdr.slow.names.empty() ||
          !parseFrame(s, hdr.slow, slow_tmp.data(), nullptr, nullptr, 0))
        fr.known = false;
      break;
    case 'G':
      if (hdr.gps.names.empty() || !parseFrame(s, hdr.gps, gps_tmp.data(), nullptr, nullptr, 0))
        fr.known = false;
      break;
    case 'H':
      if (hdr.gpshome.names.empty() ||
          !parseFrame(s, hdr.gpshome, home_tmp.data(), nullptr, nullptr, 0))
        fr.known = false;
      break;
    case 'E':
      fr.event_ok = parseEvent(s, fr.ev);
      fr.ev.offset = fr.start;
      break;
    default:
      fr.known = false;
  }
}

// True if frame fr is complete: parsed, not too long, and followed by a frame start (or the
// end of the data). Otherwise reports it, drops it and resynchronises; false.
bool Decoder::checkFrame(RunState& rs, const RawFrame& fr) {
  Stream& s = rs.s;
  const char kind = fr.kind;
  const std::size_t frame_start = fr.start;
  // "End of log" ends the session where it stands (the rest of a flash page is padding), so
  // the frame is complete without a following frame start.
  if (kind == 'E' && fr.event_ok && fr.ev.type == 255) s.end = s.pos;
  const std::size_t size = s.pos - (frame_start + 1);
  const int next = s.pos < s.end ? s.data[s.pos] : -1;
  const bool completed = isMarker(next) || (next == -1 && !s.eof);
  if (fr.known && fr.event_ok && size <= kMaxFrameLength && completed) return true;
  // Corrupt frame (spec "Log data corruption"): report, drop, resynchronise after its
  // kind byte.
  ++stats->corrupt[static_cast<std::uint8_t>(kind)];
  std::string why;
  if (!fr.known)
    why = std::string("no definition for ") + kind + " frames";
  else if (!fr.event_ok)
    why = "unknown event type " + std::to_string(fr.ev.type);
  else if (size > kMaxFrameLength)
    why = std::to_string(size) + " bytes, more than " + std::to_string(kMaxFrameLength);
  else if (s.eof || s.pos >= s.end)
    why = "truncated by the end of the data";
  else
    why = "next byte " + hex2(static_cast<unsigned>(next)) + " is not a frame start";
  warn("offset " + std::to_string(frame_start) + ": corrupt " + kind + " frame (" + why +
       "), skipped; resynchronised at the next I, S, G, H or E frame");
  if (kind == 'I' || kind == 'P') invalidateMain();
  resync(rs, frame_start + 1);
  return false;
}

// Hands a complete frame on: main frames through completeMain, the others to on_frame /
// on_event as decoded.
void Decoder::deliverFrame(RawFrame& fr, const std::function<void(const FrameView&)>& on_frame,
                           const std::function<void(const Event&)>& on_event) {
  const std::size_t frame_start = fr.start;
  switch (fr.kind) {
    case 'I':
    case 'P':
      completeMain(fr.kind, frame_start, on_frame);
      break;
    case 'S': {
      ++stats->valid['S'];
      if (on_frame) {
        FrameView v{'S', frame_start, castOut(hdr.slow, slow_tmp.data(), -1),
                    hdr.slow.names.size(), last_main_time_out};
        on_frame(v);
      }
      break;
    }
    case 'H': {
      ++stats->valid['H'];
      std::copy(home_tmp.begin(), home_tmp.end(), home_valid.begin());
      have_home = true;
      if (on_frame) {
        FrameView v{'H', frame_start, castOut(hdr.gpshome, home_valid.data(), -1),
                    hdr.gpshome.names.size(), last_main_time_out};
        on_frame(v);
      }
      break;
    }
    case 'G': {
      ++stats->valid['G'];
      if (idx_gps_time >= 0) gps_tmp[idx_gps_time] = applyRollover(gps_tmp[idx_gps_time]);
      if (on_frame) {
        FrameView v{'G', frame_start, castOut(hdr.gps, gps_tmp.data(), idx_gps_time),
                    hdr.gps.names.size(), last_main_time_out};
        on_frame(v);
      }
      break;
    }
    case 'E': {
      Event& ev = fr.ev;
      ++stats->valid['E'];
      if (ev.type == 14) {  // logging resume: accept the jump to the new iteration and time
        last_iter = static_cast<std::uint32_t>(ev.value);
        last_time = ev.time_us;
      }
      if (ev.time_us < 0) ev.time_us = last_main_time_out;
      if (on_event) on_event(ev);
      break;
    }
    default:
      break;
  }
}

void Decoder::completeMain(char kind, std::size_t offset,
                           const std::function<void(const FrameView&)>& on_frame) {
  std::int64_t* f = ring[cur].data();
  f[1] = applyRollover(f[1]);
  if (kind == 'I') {
    if (last_iter != std::numeric_limits<std::uint32_t>::max() && !plausible(f)) {
      invalidateMain();
      warn("offset " + std::to_string(offset) + ": I frame iteration " +
           std::to_string(static_cast<std::uint32_t>(f[0])) + " / time " + std::to_string(f[1]) +
           " us implausible after iteration " + std::to_string(last_iter) + " / time " +
           std::to_string(last_time) + " us, dropped");
    } else {
      main_valid = true;
    }
  } else if (main_valid && !plausible(f)) {
    invalidateMain();
    warn("offset " + std::to_string(offset) +
         ": P frame iteration / time implausible, dropped until the next I frame");
  }
  if (!main_valid) {
    ++stats->desync[static_cast<std::uint8_t>(kind)];
    return;
  }
  ++stats->valid[static_cast<std::uint8_t>(kind)];
  last_iter = static_cast<std::uint32_t>(f[0]);
  last_time = f[1];
  last_main_time_out = f[1];
  if (on_frame) {
    FrameView v{kind, offset, castOut(hdr.main, f, 1), hdr.main.names.size(), f[1]};
    on_frame(v);
  }
  if (kind == 'I') {
    prev = prev2 = f;
  } else {
    prev2 = prev;
    prev = f;
  }
  cur = (cur + 1) % 3;
}

// Spec "Event frames". Returns false for an event type whose length is unknown.
bool Decoder::parseEvent(Stream& s, Event& ev) {
  const int t = s.readByte();
  ev.type = t;
  switch (t) {
    case 0:
      ev.name = "Sync beep";
      ev.time_us = static_cast<std::int64_t>(s.readUnsignedVB()) + rollover;
      return true;
    case 13: {
      ev.name = "Inflight adjustment";
      const int fn = s.readByte();
      ev.value = fn & 0xFF;
      if (fn > 127) {
        std::uint32_t u = 0;
        for (int k = 0; k < 4; ++k)
          u |= (static_cast<std::uint32_t>(s.readByte()) & 0xFFu) << (8 * k);
        float fv;
        std::memcpy(&fv, &u, 4);
        ev.value2 = static_cast<std::int64_t>(fv);
      } else {
        ev.value2 = s.readSignedVB();
      }
      return true;
    }
    case 14:
      ev.name = "Logging resume";
      ev.value = s.readUnsignedVB();
      ev.time_us = static_cast<std::int64_t>(s.readUnsignedVB()) + rollover;
      return true;
    case 15:
      ev.name = "Disarm";
      ev.value = s.readUnsignedVB();
      return true;
    case 30:
      ev.name = "Flight mode";
      ev.value = s.readUnsignedVB();
      ev.value2 = s.readUnsignedVB();
      return true;
    case 40:
      ev.name = "IMU failure";
      ev.value = s.readUnsignedVB();
      return true;
    case 255: {
      // "End of log" then NUL; INAV writes "End of log (disarm reason:N)" then NUL.
      static const char kEnd[] = "End of log";
      for (int k = 0; k < 10; ++k) {
        const int c = s.readByte();
        if (c != static_cast<unsigned char>(kEnd[k])) return false;
      }
      ev.name = "Log clean end";
      int c = s.readByte();
      if (c == ' ') {
        static const char kReason[] = "(disarm reason:";
        for (int k = 0; k < 15; ++k)
          if (s.readByte() != static_cast<unsigned char>(kReason[k])) return false;
        ev.value = s.readByte();
        if (s.readByte() != ')') return false;
        c = s.readByte();
      }
      return c == 0;
    }
    default:
      return false;
  }
}

}  // namespace rb::alog::blackbox::detail
