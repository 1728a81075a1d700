// Betaflight blackbox reader: see logs/blackbox.hpp and "Blackbox logging internals"
// (betaflight.com/docs/development/blackbox-internals). Written from that specification; where the
// specification is silent the behaviour follows what blackbox_decode (betaflight/blackbox-tools)
// prints, so that its CSV output can serve as the golden reference.
// This file: the sessions of a file and the reader's entry points (decode, sessions, readInfo,
// read); the session header, the frames and the field encodings are in blackbox_header.cpp,
// blackbox_frames.cpp and blackbox_encoding.cpp.
#include "rotorbench/logs/blackbox.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>

#include "blackbox_internal.hpp"
#include "rotorbench/io/input_error.hpp"

namespace rb::alog::blackbox {

using detail::Decoder;

namespace {

// "Blackbox logging internals", section "Log header": every session opens with this line.
constexpr char kProductPrefix[] = "H Product:Blackbox";

std::vector<std::uint8_t> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "file", "cannot open");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError(path, 0, "file", "cannot determine size");
  in.seekg(0, std::ios::beg);
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(size));
  if (size > 0 && !in.read(reinterpret_cast<char*>(buf.data()), size))
    throw InputError(path, 0, "file", "read failed");
  return buf;
}

std::vector<std::uint64_t> findSessionStarts(const std::vector<std::uint8_t>& buf) {
  std::vector<std::uint64_t> starts;
  const std::size_t n = sizeof(kProductPrefix) - 1;
  if (buf.size() < n) return starts;
  const std::uint8_t* b = buf.data();
  const std::uint8_t* e = b + buf.size();
  const std::uint8_t* p = b;
  while (p + n <= e) {
    const void* hit = std::memchr(p, 'H', static_cast<std::size_t>(e - p - n + 1));
    if (!hit) break;
    const std::uint8_t* h = static_cast<const std::uint8_t*>(hit);
    if (std::memcmp(h, kProductPrefix, n) == 0) {
      starts.push_back(static_cast<std::uint64_t>(h - b));
      p = h + n;
    } else {
      p = h + 1;
    }
  }
  return starts;
}

struct SessionRange {
  std::uint64_t begin, end;
};

std::vector<SessionRange> ranges(const std::string& path, const std::vector<std::uint8_t>& buf) {
  if (buf.empty()) throw InputError(path, 0, "file", "empty file (0 bytes), not a blackbox log");
  const std::vector<std::uint64_t> starts = findSessionStarts(buf);
  if (starts.empty())
    throw InputError(path, 0, "H Product", "no \"H Product:Blackbox\" header: not a blackbox log");
  std::vector<SessionRange> r;
  for (std::size_t i = 0; i < starts.size(); ++i)
    r.push_back({starts[i], i + 1 < starts.size() ? starts[i + 1] : buf.size()});
  return r;
}

SessionRange pick(const std::string& path, const std::vector<SessionRange>& r, int session) {
  if (session < 1 || static_cast<std::size_t>(session) > r.size())
    throw InputError(path, 0, "session",
                     "session " + std::to_string(session) + " requested, the file holds " +
                         std::to_string(r.size()));
  return r[static_cast<std::size_t>(session - 1)];
}

LogHeader decodeBuffer(const std::string& path, const std::vector<std::uint8_t>& buf,
                       SessionRange range, const std::function<void(const FrameView&)>& on_frame,
                       const std::function<void(const Event&)>& on_event, DecodeStats* stats,
                       std::vector<std::string>* warnings) {
  Decoder d(path, buf);
  if (stats) d.stats = stats;
  d.warnings = warnings;
  d.parseHeader(range.begin, range.end);
  d.run(on_frame, on_event);
  return d.hdr;
}

std::string headerValue(const LogHeader& h, const std::string& key) {
  std::string v;
  for (const auto& [k, val] : h.lines)
    if (k == key) v = val;
  return v;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.pop_back();
  std::size_t i = 0;
  while (i < s.size() && s[i] == ' ') ++i;
  return s.substr(i);
}

// "Betaflight 4.2.9 (e097f4ab7) STM32F7X2" -> "Betaflight 4.2.9".
std::string firmwareName(const LogHeader& h) {
  const std::string rev = headerValue(h, "Firmware revision");
  if (rev.empty()) return headerValue(h, "Firmware type");
  const std::size_t sp1 = rev.find(' ');
  if (sp1 == std::string::npos) return rev;
  const std::size_t sp2 = rev.find(' ', sp1 + 1);
  return sp2 == std::string::npos ? rev : rev.substr(0, sp2);
}

bool isFormatKey(const std::string& k) {
  return k == "Product" || k == "Data version" || k.rfind("Field ", 0) == 0 ||
         k == "Firmware type" || k == "Firmware revision" || k == "Firmware date" ||
         k == "Board information" || k == "Log start datetime";
}

void addTopicFields(Topic& t, const FrameDef& d, int time_index) {
  for (std::size_t i = 0; i < d.names.size(); ++i) {
    Field f;
    f.name = d.names[i];
    f.type =
        static_cast<int>(i) == time_index ? "int64_t" : (d.is_signed[i] ? "int32_t" : "uint32_t");
    f.unit = static_cast<int>(i) == time_index ? "us" : "";
    t.fields.push_back(f);
  }
}

int indexOf(const FrameDef& d, const std::string& name) {
  for (std::size_t i = 0; i < d.names.size(); ++i)
    if (d.names[i] == name) return static_cast<int>(i);
  return -1;
}

}  // namespace

LogHeader decode(const std::string& path, int session,
                 const std::function<void(const FrameView&)>& on_frame,
                 const std::function<void(const Event&)>& on_event, DecodeStats* stats,
                 std::vector<std::string>* warnings) {
  const std::vector<std::uint8_t> buf = readFile(path);
  const std::vector<SessionRange> r = ranges(path, buf);
  return decodeBuffer(path, buf, pick(path, r, session), on_frame, on_event, stats, warnings);
}

namespace {

// Byte range, main frame count and time range of every session (decodes them all).
std::vector<Session> sessionList(const std::string& path, const std::vector<std::uint8_t>& buf,
                                 const std::vector<SessionRange>& r) {
  std::vector<Session> out;
  for (std::size_t i = 0; i < r.size(); ++i) {
    Session s;
    s.index = static_cast<int>(i) + 1;
    s.offset_begin = r[i].begin;
    s.offset_end = r[i].end;
    try {
      decodeBuffer(
          path, buf, r[i],
          [&](const FrameView& f) {
            if (f.kind != 'I' && f.kind != 'P') return;
            const double t = static_cast<double>(f.values[1]) * 1e-6;
            if (s.frames == 0) s.t_first_s = t;
            s.t_last_s = t;
            ++s.frames;
          },
          nullptr, nullptr, nullptr);
    } catch (const InputError&) {
      // A session whose header is unreadable still occupies its byte range; it has no frames.
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace

std::vector<Session> sessions(const std::string& path) {
  const std::vector<std::uint8_t> buf = readFile(path);
  return sessionList(path, buf, ranges(path, buf));
}

Info readInfo(const std::string& path, int session) {
  const std::vector<std::uint8_t> buf = readFile(path);
  const std::vector<SessionRange> r = ranges(path, buf);
  Info info;
  info.format = Format::Blackbox;
  info.file = path;
  info.size_bytes = buf.size();
  const SessionRange range = pick(path, r, session);
  info.sessions = sessionList(path, buf, r);
  Topic main{"main", 0, {}, 0}, slow{"slow", 0, {}, 0}, gps{"gps", 0, {}, 0},
      home{"gpshome", 0, {}, 0}, event{"event", 0, {}, 0};
  auto touch = [](Topic& t, double ts) {
    if (t.count == 0) t.t_first_s = ts;
    t.t_last_s = ts;
    ++t.count;
  };
  // The GPS time field's index, from the header, for the gps topic's time range.
  Decoder probe(path, buf);
  probe.parseHeader(range.begin, range.end);
  const int gps_time = indexOf(probe.hdr.gps, "time");
  const LogHeader h = decodeBuffer(
      path, buf, range,
      [&](const FrameView& f) {
        const double tm = static_cast<double>(f.last_main_time_us) * 1e-6;
        switch (f.kind) {
          case 'I':
          case 'P':
            touch(main, static_cast<double>(f.values[1]) * 1e-6);
            break;
          case 'S':
            touch(slow, tm);
            break;
          case 'H':
            touch(home, tm);
            break;
          case 'G':
            touch(gps, gps_time >= 0 ? static_cast<double>(f.values[gps_time]) * 1e-6 : tm);
            break;
          default:
            break;
        }
      },
      [&](const Event& e) {
        const double t = static_cast<double>(e.time_us) * 1e-6;
        touch(event, t);
        if (info.messages.size() < 1000) {
          char b[64];
          std::snprintf(b, sizeof b, "t=%.6f s ", t);
          std::string m = std::string(b) + "[EVENT] " + e.name;
          if (e.type == 15) m += " reason " + std::to_string(e.value);
          if (e.type == 30)
            m += " flags " + std::to_string(e.value) + " (was " + std::to_string(e.value2) + ")";
          info.messages.push_back(m);
        }
      },
      nullptr, &info.warnings);
  info.header = h.lines;
  for (const auto& [k, v] : h.lines)
    if (!isFormatKey(k)) {
      bool replaced = false;
      for (auto& p : info.params)
        if (p.first == k) {
          p.second = v;
          replaced = true;
        }
      if (!replaced) info.params.emplace_back(k, v);
    }
  info.firmware = firmwareName(h);
  info.hardware = trim(headerValue(h, "Board information"));
  info.vehicle = trim(headerValue(h, "Craft name"));
  addTopicFields(main, h.main, 1);
  addTopicFields(slow, h.slow, -1);
  addTopicFields(gps, h.gps, indexOf(h.gps, "time"));
  addTopicFields(home, h.gpshome, -1);
  event.fields.push_back({"type", "uint8_t", "", 1.0});
  event.fields.push_back({"value", "int64_t", "", 1.0});
  info.topics.push_back(main);
  if (!h.slow.names.empty()) info.topics.push_back(slow);
  if (!h.gps.names.empty()) info.topics.push_back(gps);
  if (!h.gpshome.names.empty()) info.topics.push_back(home);
  info.topics.push_back(event);
  if (main.count == 0)
    info.warnings.push_back("session " + std::to_string(session) +
                            " has no main frames (empty or aborted log)");
  return info;
}

Data read(const std::string& path, const std::vector<Request>& req, int session) {
  const std::vector<std::uint8_t> buf = readFile(path);
  const std::vector<SessionRange> r = ranges(path, buf);
  Data data;
  // Resolve the requests against the header first (parsing only the header is cheap).
  const SessionRange range = pick(path, r, session);
  Decoder probe(path, buf);
  probe.parseHeader(range.begin, range.end);
  const LogHeader& h = probe.hdr;
  struct Wanted {
    char kind;  // 'M' main, 'S', 'G', 'H', 'E'
    int index;  // field index (events: 0 type, 1 value)
    std::size_t series;
  };
  std::vector<Wanted> wanted;
  for (const Request& q : req) {
    char kind = 0;
    const FrameDef* d = nullptr;
    if (q.topic == "main") {
      kind = 'M';
      d = &h.main;
    } else if (q.topic == "slow") {
      kind = 'S';
      d = &h.slow;
    } else if (q.topic == "gps") {
      kind = 'G';
      d = &h.gps;
    } else if (q.topic == "gpshome") {
      kind = 'H';
      d = &h.gpshome;
    } else if (q.topic == "event") {
      kind = 'E';
    } else
      continue;
    int idx = -1;
    if (kind == 'E')
      idx = q.field == "type" ? 0 : (q.field == "value" ? 1 : -1);
    else
      idx = indexOf(*d, q.field);
    if (idx < 0) continue;
    Series s;
    s.topic = q.topic;
    s.instance = 0;
    s.field = q.field;
    if ((kind == 'M' && idx == 1) || (kind == 'G' && q.field == "time")) s.unit = "us";
    data.series.push_back(std::move(s));
    wanted.push_back({kind, idx, data.series.size() - 1});
  }
  const int gps_time = indexOf(h.gps, "time");
  // A main frame takes at least ~10 bytes in practice; reserve so the series do not reallocate.
  const std::size_t guess = static_cast<std::size_t>((range.end - range.begin) / 24);
  for (const Wanted& w : wanted) {
    if (w.kind != 'M') continue;
    data.series[w.series].t_s.reserve(guess);
    data.series[w.series].value.reserve(guess);
  }
  decodeBuffer(
      path, buf, range,
      [&](const FrameView& f) {
        char kind = f.kind == 'I' || f.kind == 'P' ? 'M' : f.kind;
        double t;
        if (kind == 'M')
          t = static_cast<double>(f.values[1]) * 1e-6;
        else if (kind == 'G' && gps_time >= 0)
          t = static_cast<double>(f.values[gps_time]) * 1e-6;
        else
          t = static_cast<double>(f.last_main_time_us) * 1e-6;
        for (const Wanted& w : wanted) {
          if (w.kind != kind || static_cast<std::size_t>(w.index) >= f.count) continue;
          Series& s = data.series[w.series];
          s.t_s.push_back(t);
          s.value.push_back(static_cast<double>(f.values[w.index]));
        }
      },
      [&](const Event& e) {
        for (const Wanted& w : wanted) {
          if (w.kind != 'E') continue;
          Series& s = data.series[w.series];
          s.t_s.push_back(static_cast<double>(e.time_us) * 1e-6);
          s.value.push_back(w.index == 0 ? static_cast<double>(e.type)
                                         : static_cast<double>(e.type == 0 ? e.time_us : e.value));
        }
      },
      nullptr, &data.warnings);
  return data;
}

}  // namespace rb::alog::blackbox
