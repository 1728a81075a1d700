// ArduPilot DataFlash reader; see logs/dataflash.hpp for the format and the decisions taken.
// Spec: ArduPilot libraries/AP_Logger/LogStructure.h (format characters, log_Format,
// log_Format_Units, log_Unit, log_Format_Multiplier, log_Units[], log_Multipliers[]).
// This file: RecordView, visit, readInfo and read on top of the record scanner
// (dataflash_scanner.cpp).
#include "rotorbench/logs/dataflash.hpp"

#include <algorithm>
#include <charconv>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <unordered_map>
#include <utility>

#include "dataflash_internal.hpp"

namespace rb::alog::dataflash {

using detail::fixedString;
using detail::isLegacyScaled;
using detail::isStringChar;
using detail::kNaN;
using detail::load;
using detail::readNumber;
using detail::Scanner;
using detail::toInt64;

namespace {

constexpr std::size_t kMaxMessages = 1000;

std::string floatText(float v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// Index stored for `instance` in a small instance -> index list (a message type has only a few
// instances, so a linear scan beats a map); kNoIndex if it has none yet.
constexpr std::size_t kNoIndex = static_cast<std::size_t>(-1);
std::size_t indexOfInstance(const std::vector<std::pair<int, std::size_t>>& by_instance, int instance) {
  for (const auto& e : by_instance)
    if (e.first == instance) return e.second;
  return kNoIndex;
}

int recordInstance(const MessageFormat& f, const std::uint8_t* rec) {
  if (f.instance_field < 0) return 0;
  // instance fields are integers (checked when chosen); clamp so a damaged value stays an int
  const std::int64_t v = toInt64(readNumber(f, rec, static_cast<std::size_t>(f.instance_field)));
  return static_cast<int>(std::clamp<std::int64_t>(v, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
}

/// "ArduCopter V4.6.2 (1ebd4d99)" -> "ArduCopter V4.6.2"; "" if the text does not name a program.
std::string firmwareFromText(std::string_view s) {
  static const char* kPrograms[] = {"Ardu", "APM:", "Rover", "AntennaTracker", "Blimp", "AP_Periph"};
  bool prog = false;
  for (const char* p : kPrograms)
    if (s.rfind(p, 0) == 0) prog = true;
  if (!prog || s.find(" V") == std::string_view::npos) return "";
  const std::size_t paren = s.find(" (");
  return std::string(s.substr(0, paren));
}

/// "Pixhawk4 0047002B 34385105 36363539" -> "Pixhawk4" (board name and 96-bit serial).
std::string boardFromText(std::string_view s) {
  const std::size_t sp = s.find(' ');
  if (sp == std::string_view::npos || sp == 0) return "";
  std::string_view rest = s.substr(sp + 1);
  for (int k = 0; k < 3; ++k) {
    if (rest.size() < 8) return "";
    for (std::size_t j = 0; j < 8; ++j)
      if (!std::isxdigit(static_cast<unsigned char>(rest[j]))) return "";
    rest.remove_prefix(8);
    if (k < 2) {
      if (rest.empty() || rest[0] != ' ') return "";
      rest.remove_prefix(1);
    }
  }
  if (!rest.empty()) return "";
  return std::string(s.substr(0, sp));
}

}  // namespace

// ---- RecordView ----
ValueKind RecordView::kind(std::size_t i) const {
  switch (f_->fields[i].type) {
    case 'b': case 'h': case 'i': case 'q': case 'M': return ValueKind::Int;
    case 'B': case 'H': case 'I': case 'Q': return ValueKind::UInt;
    case 'n': case 'N': case 'Z': return ValueKind::String;
    default: return ValueKind::Float;
  }
}
std::int64_t RecordView::asInt(std::size_t i) const {
  const FieldLayout& fl = f_->fields[i];
  const std::uint8_t* p = rec_ + fl.offset;
  switch (fl.type) {
    case 'b': return load<std::int8_t>(p);
    case 'B': case 'M': return load<std::uint8_t>(p);
    case 'h': case 'c': return load<std::int16_t>(p);
    case 'H': case 'C': return load<std::uint16_t>(p);
    case 'i': case 'e': case 'L': return load<std::int32_t>(p);
    case 'I': case 'E': return load<std::uint32_t>(p);
    case 'q': return load<std::int64_t>(p);
    case 'Q': return static_cast<std::int64_t>(load<std::uint64_t>(p));
    case 'f': return toInt64(load<float>(p));
    case 'd': return toInt64(load<double>(p));
    default: return 0;
  }
}
std::uint64_t RecordView::asUInt(std::size_t i) const {
  if (f_->fields[i].type == 'Q') return load<std::uint64_t>(rec_ + f_->fields[i].offset);
  return static_cast<std::uint64_t>(asInt(i));
}
double RecordView::value(std::size_t i) const { return readNumber(*f_, rec_, i); }
std::string_view RecordView::text(std::size_t i) const {
  const FieldLayout& fl = f_->fields[i];
  if (!isStringChar(fl.type)) return {};
  return fixedString(rec_ + fl.offset, fl.size);
}
int RecordView::instance() const { return recordInstance(*f_, rec_); }

// ---- visit ----
ScanSummary visit(const std::string& path, const std::function<void(const RecordView&)>& fn) {
  Scanner sc(path);
  sc.run([&](const MessageFormat& f, const std::uint8_t* rec, std::uint64_t off, double t) {
    if (fn) fn(RecordView(f, rec, off, t));
  });
  ScanSummary s;
  s.size_bytes = sc.size();
  s.records = sc.records();
  s.bytes_skipped = sc.bytesSkipped();
  s.warnings = std::move(sc.warnings());
  return s;
}

// ---- readInfo ----
namespace {

// Per message id: the format last seen under it, its topics by instance, and which of the
// records readInfo interprets it is (looked up once per format, not per record).
struct InfoPerType {
  enum Special { kNone = 0, kParm, kMsg, kVer };
  const MessageFormat* fmt = nullptr;
  std::vector<std::pair<int, std::size_t>> topics;  // instance -> index in info.topics
  Special special = kNone;
  int a = -1, b = -1;  // field indices: PARM Name/Value, MSG Message, VER FWS
};

// What readInfo accumulates over the records.
struct InfoState {
  explicit InfoState(Info& i) : info(i) {}
  Info& info;
  std::vector<InfoPerType> per = std::vector<InfoPerType>(256);
  std::map<std::pair<std::string, int>, std::size_t> index;  // (name, instance) -> topic
  std::vector<const MessageFormat*> topic_fmt;
  std::map<std::string, std::size_t> param_index;
  double t_first = kNaN, t_last = kNaN;
};

// A new format under an id: resets its entry and notes whether its records are PARM, MSG or VER
// records with the expected string fields.
void classifyFormat(InfoPerType& pt, const MessageFormat& f) {
  pt = InfoPerType{};
  pt.fmt = &f;
  auto field = [&](const char* name) -> int {
    for (std::size_t i = 0; i < f.fields.size(); ++i)
      if (f.fields[i].name == name) return static_cast<int>(i);
    return -1;
  };
  if (f.name == "PARM") {
    pt.a = field("Name");
    pt.b = field("Value");
    if (pt.a >= 0 && pt.b >= 0 && isStringChar(f.fields[static_cast<std::size_t>(pt.a)].type)) pt.special = InfoPerType::kParm;
  } else if (f.name == "MSG") {
    pt.a = field("Message");
    if (pt.a >= 0 && isStringChar(f.fields[static_cast<std::size_t>(pt.a)].type)) pt.special = InfoPerType::kMsg;
  } else if (f.name == "VER") {
    pt.a = field("FWS");
    if (pt.a >= 0 && isStringChar(f.fields[static_cast<std::size_t>(pt.a)].type)) pt.special = InfoPerType::kVer;
  }
}

// The topic of (f's name, inst), created on its first record; counts the record and its time.
void countRecord(InfoState& st, InfoPerType& pt, const MessageFormat& f, int inst, double t) {
  std::size_t ti = indexOfInstance(pt.topics, inst);
  if (ti == kNoIndex) {
    const auto [it, fresh] = st.index.try_emplace(std::make_pair(f.name, inst), st.info.topics.size());
    if (fresh) {
      Topic tp;
      tp.name = f.name;
      tp.instance = inst;
      st.info.topics.push_back(std::move(tp));
      st.topic_fmt.push_back(&f);
    }
    ti = it->second;
    pt.topics.emplace_back(inst, ti);
  }
  Topic& tp = st.info.topics[ti];
  ++tp.count;
  if (!std::isnan(t)) {
    if (std::isnan(tp.t_first_s)) tp.t_first_s = t;
    tp.t_last_s = t;
    if (std::isnan(st.t_first)) st.t_first = t;
    st.t_last = t;
  }
}

// PARM: the last value of each parameter; MSG: the message list and the firmware, board and
// frame it names; VER: the firmware.
void interpretRecord(InfoState& st, const InfoPerType& pt, const MessageFormat& f, const std::uint8_t* rec,
                     double t) {
  Info& info = st.info;
  const RecordView v(f, rec, 0, t);
  if (pt.special == InfoPerType::kParm) {
    const std::string name(v.text(static_cast<std::size_t>(pt.a)));
    const std::size_t vi = static_cast<std::size_t>(pt.b);
    const std::string val = f.fields[vi].type == 'f' ? floatText(static_cast<float>(v.value(vi)))
                                                      : std::to_string(v.value(vi));
    const auto [it, fresh] = st.param_index.try_emplace(name, info.params.size());
    if (fresh) info.params.emplace_back(name, val);
    else info.params[it->second].second = val;
  } else if (pt.special == InfoPerType::kMsg) {
    const std::string_view text = v.text(static_cast<std::size_t>(pt.a));
    if (info.messages.size() < kMaxMessages) {
      char buf[48];
      if (std::isnan(t)) std::snprintf(buf, sizeof buf, "t=? s ");
      else std::snprintf(buf, sizeof buf, "t=%.3f s ", t);
      info.messages.push_back(std::string(buf) + std::string(text));
    }
    if (info.firmware.empty()) info.firmware = firmwareFromText(text);
    if (info.hardware.empty()) info.hardware = boardFromText(text);
    if (text.rfind("Frame: ", 0) == 0) info.vehicle = std::string(text.substr(7));
  } else if (pt.special == InfoPerType::kVer) {
    const std::string fw = firmwareFromText(v.text(static_cast<std::size_t>(pt.a)));
    if (!fw.empty()) info.firmware = fw;  // VER is authoritative over MSG text
  }
}

// Fields of every topic with their units and multipliers (known only after the whole file),
// the single session and the scan summary.
void finishInfo(Scanner& sc, const InfoState& st) {
  Info& info = st.info;
  for (std::size_t ti = 0; ti < info.topics.size(); ++ti) {
    const MessageFormat& f = *st.topic_fmt[ti];
    for (std::size_t i = 0; i < f.fields.size(); ++i) {
      Field fl;
      fl.name = f.fields[i].name;
      fl.type = f.format.empty() ? std::string() : std::string(1, f.fields[i].type);
      fl.unit = sc.unitOf(f, i);
      fl.multiplier = sc.multiplierOf(f, i);
      info.topics[ti].fields.push_back(std::move(fl));
    }
  }
  if (info.vehicle.empty() && !info.firmware.empty()) info.vehicle = info.firmware.substr(0, info.firmware.find(' '));
  Session s;
  s.index = 1;
  s.offset_begin = 0;
  s.offset_end = sc.size();
  s.t_first_s = st.t_first;
  s.t_last_s = st.t_last;
  s.frames = sc.records();
  info.sessions.push_back(s);
  info.header.emplace_back("formats_defined", std::to_string(sc.formatsDefined()));
  info.header.emplace_back("records", std::to_string(sc.records()));
  info.header.emplace_back("bytes_skipped", std::to_string(sc.bytesSkipped()));
  info.warnings = std::move(sc.warnings());
}

}  // namespace

Info readInfo(const std::string& path) {
  Scanner sc(path);
  Info info;
  info.format = Format::DataFlash;
  info.file = path;
  info.size_bytes = sc.size();
  InfoState st(info);
  sc.run([&](const MessageFormat& f, const std::uint8_t* rec, std::uint64_t, double t) {
    InfoPerType& pt = st.per[f.id];
    if (pt.fmt != &f) classifyFormat(pt, f);
    countRecord(st, pt, f, recordInstance(f, rec), t);
    if (pt.special != InfoPerType::kNone) interpretRecord(st, pt, f, rec, t);
  });
  finishInfo(sc, st);
  return info;
}

// ---- read ----
namespace {

// One requested field of a format, with the series it fills per instance.
struct ReadTarget {
  std::size_t req;
  std::size_t field;
  std::vector<std::pair<int, std::size_t>> series;  // instance -> series index
};
struct ReadPlan {
  std::vector<ReadTarget> targets;
};
// Where series k comes from (for its unit and multiplier, and the output order).
struct SeriesSrc {
  const MessageFormat* fmt;
  std::size_t field;
  std::size_t req;
};

// What read accumulates over the records.
struct ReadState {
  ReadState(const std::vector<Request>& r, Data& d) : req(r), data(d) {}
  const std::vector<Request>& req;
  Data& data;
  std::unordered_map<const MessageFormat*, ReadPlan> plans;
  std::vector<std::pair<const MessageFormat*, ReadPlan*>> last =
      std::vector<std::pair<const MessageFormat*, ReadPlan*>>(256, {nullptr, nullptr});  // per id: plan of its format
  std::vector<SeriesSrc> src;
  std::multimap<std::string, std::size_t> by_topic;  // requests grouped by topic name for the plan building
};

// The plan of format f: the requested fields it has, built on its first record.
ReadPlan& planFor(ReadState& st, const MessageFormat& f) {
  ReadPlan* planp = st.last[f.id].first == &f ? st.last[f.id].second : nullptr;
  if (planp) return *planp;
  const auto [pit, fresh] = st.plans.try_emplace(&f);
  planp = &pit->second;
  st.last[f.id] = {&f, planp};
  if (fresh) {
    const auto range = st.by_topic.equal_range(f.name);
    for (auto it = range.first; it != range.second; ++it) {
      const Request& rq = st.req[it->second];
      if (f.instance_field < 0 && rq.instance > 0) continue;
      for (std::size_t i = 0; i < f.fields.size(); ++i)
        if (f.fields[i].name == rq.field && !isStringChar(f.fields[i].type)) {
          planp->targets.push_back(ReadTarget{it->second, i, {}});
          break;
        }
    }
  }
  return *planp;
}

// The series of target tg for instance inst, created on its first record.
std::size_t seriesFor(ReadState& st, ReadTarget& tg, const MessageFormat& f, int inst) {
  std::size_t si = indexOfInstance(tg.series, inst);
  if (si != kNoIndex) return si;
  // same (request, instance) may already exist from an earlier definition of the type
  for (std::size_t k = 0; k < st.data.series.size(); ++k)
    if (st.src[k].req == tg.req && st.data.series[k].instance == inst) si = k;
  if (si == kNoIndex) {
    Series s;
    s.topic = f.name;
    s.instance = inst;
    s.field = st.req[tg.req].field;
    st.data.series.push_back(std::move(s));
    st.src.push_back(SeriesSrc{&f, tg.field, tg.req});
    si = st.data.series.size() - 1;
  }
  tg.series.emplace_back(inst, si);
  return si;
}

// Appends the requested values of one record.
void readRecord(ReadState& st, const MessageFormat& f, const std::uint8_t* rec, double t) {
  ReadPlan& plan = planFor(st, f);
  if (plan.targets.empty()) return;
  const int inst = recordInstance(f, rec);
  for (ReadTarget& tg : plan.targets) {
    const Request& rq = st.req[tg.req];
    if (rq.instance >= 0 && f.instance_field >= 0 && inst != rq.instance) continue;
    Series& s = st.data.series[seriesFor(st, tg, f, inst)];
    s.t_s.push_back(t);
    s.value.push_back(readNumber(f, rec, tg.field));
  }
}

// Units and MULT multipliers (known only now: FMTU/UNIT/MULT often follow the data), then the
// order: by request, then instance.
void finishData(Scanner& sc, ReadState& st) {
  Data& data = st.data;
  const std::vector<SeriesSrc>& src = st.src;
  for (std::size_t k = 0; k < data.series.size(); ++k) {
    const MessageFormat& f = *src[k].fmt;
    const std::size_t i = src[k].field;
    data.series[k].unit = sc.unitOf(f, i);
    if (!isLegacyScaled(f.fields[i].type)) {
      const double m = sc.multiplierOf(f, i);
      if (m != 1.0)
        for (double& v : data.series[k].value) v *= m;
    }
  }
  std::vector<std::size_t> order(data.series.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (src[a].req != src[b].req) return src[a].req < src[b].req;
    return data.series[a].instance < data.series[b].instance;
  });
  std::vector<Series> sorted;
  sorted.reserve(order.size());
  for (std::size_t k : order) sorted.push_back(std::move(data.series[k]));
  data.series = std::move(sorted);
  data.warnings = std::move(sc.warnings());
}

}  // namespace

Data read(const std::string& path, const std::vector<Request>& req) {
  Scanner sc(path);
  Data data;
  ReadState st(req, data);
  for (std::size_t r = 0; r < req.size(); ++r) st.by_topic.emplace(req[r].topic, r);
  sc.run([&](const MessageFormat& f, const std::uint8_t* rec, std::uint64_t, double t) { readRecord(st, f, rec, t); });
  finishData(sc, st);
  return data;
}

}  // namespace rb::alog::dataflash
