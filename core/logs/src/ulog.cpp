// PX4 ULog reader. Spec: PX4 user guide, "ULog File Format" (dev_log/ulog_file_format); section
// names below refer to it. Behaviour on details the spec leaves open (appended data, trailing
// padding, dropout timestamps) follows pyulog, the reference reader, so that the golden tests can
// compare exactly.
// This file: the base types, and readInfo / read on top of the parser (ulog_parser.cpp,
// ulog_data.cpp).
#include "rotorbench/logs/ulog.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <map>
#include <unordered_map>

#include "ulog_internal.hpp"

namespace rb::alog::ulog {

using detail::decode;
using detail::hexBytes;
using detail::Parser;

namespace {

const char* mavTypeName(int t) {
  static const char* names[] = {"generic", "fixed wing", "quadrotor", "coaxial helicopter", "helicopter",
                                "antenna tracker", "ground control station", "airship", "free balloon", "rocket",
                                "ground rover", "surface boat", "submarine", "hexarotor", "octorotor", "tricopter",
                                "flapping wing", "kite", "onboard controller", "VTOL tailsitter duorotor",
                                "VTOL tailsitter quadrotor", "VTOL tiltrotor", "VTOL standard (fixed rotor)",
                                "VTOL tailsitter", "VTOL tiltwing", "VTOL reserved", "gimbal", "ADS-B",
                                "parafoil", "dodecarotor"};
  if (t >= 0 && t < int(sizeof names / sizeof names[0])) return names[t];
  return "unknown";
}

std::string fmtTime(std::uint64_t us) {
  char b[48];
  std::snprintf(b, sizeof b, "t=%.3f s", double(us) * 1e-6);
  return b;
}

/// Collects everything readInfo needs except data values.
class InfoVisitor : public Visitor {
 public:
  std::vector<std::pair<std::string, std::string>> info, multi, defaults, params;
  std::unordered_map<std::string, std::size_t> info_idx, param_idx;
  std::unordered_map<std::string, std::size_t> multi_last;
  std::vector<std::string> messages, warnings;
  std::uint64_t dropped_messages = 0, dropouts = 0, dropout_ms = 0;
  int ver_sw_release = 0;
  bool has_release = false;

  void onInfo(const KeyValue& kv) override {
    auto it = info_idx.find(kv.key);
    if (it == info_idx.end()) {
      info_idx[kv.key] = info.size();
      info.emplace_back(kv.key, kv.text);
    } else {
      info[it->second].second = kv.text;
    }
    if (kv.key == "ver_sw_release" && !kv.is_string) {
      ver_sw_release = int(std::uint32_t(kv.integer));
      has_release = true;
    }
  }
  void onInfoMultiple(const KeyValue& kv, bool cont) override {
    auto it = multi_last.find(kv.key);
    if (cont && it != multi_last.end()) {
      multi[it->second].second += kv.text;
    } else {
      multi_last[kv.key] = multi.size();
      multi.emplace_back(kv.key, kv.text);
    }
  }
  void onParameter(const KeyValue& kv, bool, std::uint64_t) override {
    auto it = param_idx.find(kv.key);
    if (it == param_idx.end()) {
      param_idx[kv.key] = params.size();
      params.emplace_back(kv.key, kv.text);
    } else {
      params[it->second].second = kv.text;
    }
  }
  void onDefaultParameter(const KeyValue& kv, std::uint8_t types) override {
    if (types & 1u) defaults.emplace_back("param_default_system." + kv.key, kv.text);
    if (types & 2u) defaults.emplace_back("param_default_airframe." + kv.key, kv.text);
  }
  void onLogged(const LoggedString& ls) override {
    if (messages.size() >= 1000) {
      ++dropped_messages;
      return;
    }
    std::string s = fmtTime(ls.timestamp_us) + " [" + levelName(ls.level) + "] ";
    if (ls.tag >= 0) s += "(tag " + std::to_string(ls.tag) + ") ";
    messages.push_back(s + ls.text);
  }
  void onDropout(const Dropout& d) override {
    ++dropouts;
    dropout_ms += d.duration_ms;
    if (dropouts > 100) return;  // all of them are summed up in header "ulog.dropouts"
    warnings.push_back("offset " + std::to_string(d.offset) + ": dropout of " + std::to_string(d.duration_ms) +
                       " ms (logger buffer overflow) after " + fmtTime(d.timestamp_us));
  }
  void onWarning(const std::string& w) override { warnings.push_back(w); }
};

std::string find(const std::vector<std::pair<std::string, std::string>>& kv, const std::string& k) {
  for (const auto& p : kv)
    if (p.first == k) return p.second;
  return "";
}

class DataVisitor : public Visitor {
 public:
  struct Target {
    std::uint32_t offset;
    BaseType type;
    std::size_t series;
  };
  DataVisitor(const std::vector<Request>& req) : req_(req) {}

  bool onSubscription(const Subscription& sub) override {
    if (!sub.valid) return false;
    std::vector<Target> targets;
    for (std::size_t ri = 0; ri < req_.size(); ++ri) {
      const Request& r = req_[ri];
      if (r.topic != sub.name || (r.instance >= 0 && r.instance != int(sub.multi_id))) continue;
      const FlatField* f = nullptr;
      for (const FlatField& ff : sub.fields)
        if (!ff.padding && ff.name == r.field) {
          f = &ff;
          break;
        }
      if (!f) {
        const std::string key = sub.name + "\n" + r.field;
        if (missing_.insert({key, 1}).second)
          warnings.push_back("offset " + std::to_string(sub.offset) + ": topic '" + sub.name + "' has no field '" +
                             r.field + "'");
        continue;
      }
      const std::pair<std::size_t, int> key{ri, int(sub.multi_id)};
      auto it = series_idx_.find(key);
      std::size_t si;
      if (it == series_idx_.end()) {
        si = series.size();
        series_idx_[key] = si;
        Series s;
        s.topic = sub.name;
        s.instance = sub.multi_id;
        s.field = r.field;
        series.push_back(std::move(s));
        order.push_back(key);
      } else {
        si = it->second;
      }
      targets.push_back({f->offset, f->type, si});
    }
    if (targets_.size() <= sub.index) targets_.resize(sub.index + 1);
    targets_[sub.index] = std::move(targets);
    return !targets_[sub.index].empty();
  }
  void onData(const Subscription& sub, const std::uint8_t* p, std::uint32_t, std::uint64_t ts) override {
    const double t = double(ts) * 1e-6;
    for (const Target& tg : targets_[sub.index]) {
      Series& s = series[tg.series];
      s.t_s.push_back(t);
      s.value.push_back(decode(p + tg.offset, tg.type));
    }
  }
  void onWarning(const std::string& w) override { warnings.push_back(w); }

  std::vector<Series> series;
  std::vector<std::pair<std::size_t, int>> order;
  std::vector<std::string> warnings;

 private:
  const std::vector<Request>& req_;
  std::map<std::pair<std::size_t, int>, std::size_t> series_idx_;
  std::map<std::string, int> missing_;
  std::vector<std::vector<Target>> targets_;
};

}  // namespace

int baseTypeSize(BaseType t) {
  switch (t) {
    case BaseType::Int8: case BaseType::UInt8: case BaseType::Bool: case BaseType::Char: return 1;
    case BaseType::Int16: case BaseType::UInt16: return 2;
    case BaseType::Int32: case BaseType::UInt32: case BaseType::Float: return 4;
    case BaseType::Int64: case BaseType::UInt64: case BaseType::Double: return 8;
  }
  return 1;
}

const char* baseTypeName(BaseType t) {
  switch (t) {
    case BaseType::Int8: return "int8_t";
    case BaseType::UInt8: return "uint8_t";
    case BaseType::Int16: return "int16_t";
    case BaseType::UInt16: return "uint16_t";
    case BaseType::Int32: return "int32_t";
    case BaseType::UInt32: return "uint32_t";
    case BaseType::Int64: return "int64_t";
    case BaseType::UInt64: return "uint64_t";
    case BaseType::Float: return "float";
    case BaseType::Double: return "double";
    case BaseType::Bool: return "bool";
    case BaseType::Char: return "char";
  }
  return "?";
}

bool parseBaseType(const std::string& n, BaseType* out) {
  static const std::pair<const char*, BaseType> table[] = {
      {"int8_t", BaseType::Int8},   {"uint8_t", BaseType::UInt8},   {"int16_t", BaseType::Int16},
      {"uint16_t", BaseType::UInt16}, {"int32_t", BaseType::Int32}, {"uint32_t", BaseType::UInt32},
      {"int64_t", BaseType::Int64}, {"uint64_t", BaseType::UInt64}, {"float", BaseType::Float},
      {"double", BaseType::Double}, {"bool", BaseType::Bool},       {"char", BaseType::Char}};
  for (const auto& e : table)
    if (n == e.first) {
      *out = e.second;
      return true;
    }
  return false;
}

const char* levelName(std::uint8_t level) {
  static const char* names[] = {"EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG"};
  if (level >= '0' && level <= '7') return names[level - '0'];
  return "UNKNOWN";
}

ParseSummary parse(const std::string& path, Visitor& v) {
  Parser p(path, v);
  return p.run();
}

namespace {

// Header entries (file header, flag bits, sync and dropout counts, then the info, multi-info and
// default-parameter messages), parameters, logged strings and warnings.
void infoHeader(const ParseSummary& s, InfoVisitor& iv, Info& info) {
  auto& h = info.header;
  h.emplace_back("ulog.version", std::to_string(s.header.version));
  h.emplace_back("ulog.start_time_us", std::to_string(s.header.timestamp_us));
  h.emplace_back("ulog.compat_flags", hexBytes(s.flags.compat.data(), 8));
  h.emplace_back("ulog.incompat_flags", hexBytes(s.flags.incompat.data(), 8));
  if (s.flags.dataAppended()) {
    std::string a;
    for (std::uint64_t o : s.flags.appended_offsets)
      if (o) a += (a.empty() ? "" : ",") + std::to_string(o);
    h.emplace_back("ulog.appended_offsets", a);
  }
  h.emplace_back("ulog.sync_messages", std::to_string(s.sync_count));
  if (iv.dropouts) h.emplace_back("ulog.dropouts", std::to_string(iv.dropouts) + ", total " + std::to_string(iv.dropout_ms) + " ms");
  for (auto& kv : iv.info) h.push_back(kv);
  for (auto& kv : iv.multi) h.push_back(kv);
  for (auto& kv : iv.defaults) h.push_back(kv);
  info.params = iv.params;
  info.messages = std::move(iv.messages);
  info.warnings = std::move(iv.warnings);
  if (iv.dropouts > 100)
    info.warnings.push_back(std::to_string(iv.dropouts - 100) + " further dropouts not listed (see ulog.dropouts)");
  if (iv.dropped_messages)
    info.warnings.push_back(std::to_string(iv.dropped_messages) + " further logged strings not listed (cap 1000)");
}

// Firmware, hardware and vehicle type from the info messages and MAV_TYPE.
void infoIdentity(const InfoVisitor& iv, Info& info) {
  // Firmware: PX4 packs ver_sw_release as 0xMMmmppTT (major, minor, patch, type: >= 64 alpha,
  // >= 128 beta, >= 192 RC, 255 release; below 64 a development build).
  const std::string sys = find(iv.info, "sys_name");
  const std::string sysname = sys.empty() ? std::string("PX4") : sys;
  const std::uint32_t rel = std::uint32_t(iv.ver_sw_release);
  if (iv.has_release && rel != 0) {
    const unsigned type = rel & 0xff;
    const char* ts = type >= 255 ? "" : type >= 192 ? " (RC)" : type >= 128 ? " (beta)" : type >= 64 ? " (alpha)" : " (dev)";
    info.firmware = sysname + " v" + std::to_string(rel >> 24) + "." + std::to_string((rel >> 16) & 0xff) + "." +
                    std::to_string((rel >> 8) & 0xff) + ts;
  } else if (!find(iv.info, "ver_sw").empty()) {
    info.firmware = sysname + " " + find(iv.info, "ver_sw");
  } else {
    info.firmware = sys;
  }
  info.hardware = find(iv.info, "ver_hw");
  const std::string sub = find(iv.info, "ver_hw_subtype");
  if (!sub.empty()) info.hardware += " " + sub;
  const std::string mcu = find(iv.info, "sys_mcu");
  if (!mcu.empty()) info.hardware += (info.hardware.empty() ? "" : " ") + std::string("(") + mcu + ")";
  const std::string mav = find(iv.params, "MAV_TYPE");
  if (!mav.empty()) {
    int t = -1;
    std::from_chars(mav.data(), mav.data() + mav.size(), t);
    info.vehicle = std::string(mavTypeName(t)) + " (MAV_TYPE " + mav + ")";
  }
}

// Topics: one per (name, multi_id); a re-subscription (after R) adds to the same topic. Sorted
// by name, then instance.
void infoTopics(const ParseSummary& s, Info& info) {
  std::map<std::pair<std::string, int>, std::size_t> idx;
  for (const Subscription& sb : s.subscriptions) {
    if (!sb.valid) continue;
    const std::pair<std::string, int> key{sb.name, int(sb.multi_id)};
    auto it = idx.find(key);
    if (it == idx.end()) {
      Topic t;
      t.name = sb.name;
      t.instance = sb.multi_id;
      for (const FlatField& f : sb.fields)
        if (!f.padding) t.fields.push_back(Field{f.name, baseTypeName(f.type), "", 1.0});
      idx[key] = info.topics.size();
      info.topics.push_back(std::move(t));
      it = idx.find(key);
    }
    Topic& t = info.topics[it->second];
    if (sb.count > 0) {
      if (t.count == 0) t.t_first_s = double(sb.t_first_us) * 1e-6;
      t.t_last_s = double(sb.t_last_us) * 1e-6;
    }
    t.count += sb.count;
  }
  std::sort(info.topics.begin(), info.topics.end(), [](const Topic& a, const Topic& b) {
    return a.name != b.name ? a.name < b.name : a.instance < b.instance;
  });
}

}  // namespace

Info readInfo(const std::string& path) {
  InfoVisitor iv;
  const ParseSummary s = parse(path, iv);
  Info info;
  info.format = Format::ULog;
  info.file = path;
  info.size_bytes = s.size_bytes;
  infoHeader(s, iv, info);
  infoIdentity(iv, info);
  infoTopics(s, info);

  // The whole file is one session.
  Session ses;
  ses.index = 1;
  ses.offset_begin = 0;
  ses.offset_end = s.size_bytes;
  ses.t_first_s = double(s.header.timestamp_us) * 1e-6;
  ses.t_last_s = double(s.last_timestamp_us) * 1e-6;
  for (const Topic& t : info.topics) ses.frames += t.count;
  info.sessions.push_back(ses);
  return info;
}

Data read(const std::string& path, const std::vector<Request>& req) {
  DataVisitor dv(req);
  parse(path, dv);
  Data d;
  std::vector<std::size_t> perm(dv.series.size());
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = i;
  std::sort(perm.begin(), perm.end(), [&](std::size_t a, std::size_t b) { return dv.order[a] < dv.order[b]; });
  d.series.reserve(perm.size());
  for (std::size_t i : perm) d.series.push_back(std::move(dv.series[i]));
  d.warnings = std::move(dv.warnings);
  return d;
}

}  // namespace rb::alog::ulog
