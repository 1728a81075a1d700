// The diagnosis report's JSON document (diagnose/report.hpp, schema rotorbench-diagnosis/1).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "rotorbench/diagnose/report.hpp"
#include "utf8.hpp"

namespace rb::diag {

namespace {

using detail::nextCodePoint;

class JsonWriter {
 public:
  JsonWriter& open(char bracket, bool one_line = false) {
    separate();
    out_ += bracket;
    levels_.push_back({bracket == '{' ? '}' : ']', one_line, true});
    return *this;
  }
  JsonWriter& close() {
    const Level l = levels_.back();
    levels_.pop_back();
    if (!l.first && !l.one_line) newline();
    out_ += l.closer;
    return *this;
  }
  JsonWriter& key(const char* k) {
    separate();
    appendString(k);
    out_ += ": ";
    after_key_ = true;
    return *this;
  }
  JsonWriter& str(const std::string& s) {
    separate();
    appendString(s);
    return *this;
  }
  JsonWriter& optStr(const std::string& s) { return s.empty() ? null() : str(s); }
  JsonWriter& null() { return raw("null"); }
  JsonWriter& boolean(bool b) { return raw(b ? "true" : "false"); }
  JsonWriter& count(std::size_t n) { return raw(std::to_string(n)); }
  /// Shortest text that reads back to the same double; null for NaN and infinities.
  JsonWriter& number(double v) {
    if (!std::isfinite(v)) return null();
    char buf[32];
    const std::to_chars_result res = std::to_chars(buf, buf + sizeof buf, v);
    return raw(std::string(buf, res.ptr));
  }
  JsonWriter& strings(const std::vector<std::string>& v) {
    open('[', true);
    for (const std::string& s : v) str(s);
    return close();
  }
  std::string text() const { return out_ + "\n"; }

 private:
  struct Level {
    char closer;
    bool one_line, first;
  };
  JsonWriter& raw(const std::string& token) {
    separate();
    out_ += token;
    return *this;
  }
  void newline() { out_ += '\n' + std::string(2 * levels_.size(), ' '); }
  // Before a value or a key: the comma and line break of the enclosing container.
  void separate() {
    if (after_key_) {
      after_key_ = false;
      return;
    }
    if (levels_.empty()) return;
    Level& l = levels_.back();
    if (!l.first) out_ += l.one_line ? ", " : ",";
    if (!l.one_line) newline();
    l.first = false;
  }
  // ASCII only: quotes, backslashes and control characters escaped, everything beyond ASCII as
  // \uXXXX (UTF-16 surrogate pairs above U+FFFF).
  void appendString(const std::string& s) {
    const auto u = [this](unsigned v) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "\\u%04x", v);
      out_ += buf;
    };
    out_ += '"';
    for (std::size_t i = 0; i < s.size();) {
      const char32_t cp = nextCodePoint(s, i);
      switch (cp) {
        case '"': out_ += "\\\""; break;
        case '\\': out_ += "\\\\"; break;
        case '\n': out_ += "\\n"; break;
        case '\r': out_ += "\\r"; break;
        case '\t': out_ += "\\t"; break;
        case '\b': out_ += "\\b"; break;
        case '\f': out_ += "\\f"; break;
        default:
          if (cp >= 0x20 && cp < 0x7F) {
            out_ += static_cast<char>(cp);
          } else if (cp < 0x10000) {
            u(cp);
          } else {
            u(0xD800 + ((cp - 0x10000) >> 10));
            u(0xDC00 + ((cp - 0x10000) & 0x3FF));
          }
      }
    }
    out_ += '"';
  }

  std::string out_;
  std::vector<Level> levels_;
  bool after_key_ = false;
};

void gapJson(JsonWriter& j, const GapMetrics& g) {
  j.open('{');
  j.key("n").count(g.n);
  j.key("rmse").number(g.rmse);
  j.key("nrmse").number(g.nrmse);
  j.key("fit_pct").number(g.fit_pct);
  j.key("theil_u").number(g.theil_u);
  j.key("theil_bias").number(g.theil_bias);
  j.key("theil_variance").number(g.theil_variance);
  j.key("theil_covariance").number(g.theil_covariance);
  j.key("rmse_zero").number(g.rmse_zero);
  j.key("rmse_mean").number(g.rmse_mean);
  j.key("noise_floor").number(g.noise_floor);
  j.close();
}

void channelGapsJson(JsonWriter& j, const std::vector<ChannelGap>& gaps) {
  j.open('[');
  for (const ChannelGap& c : gaps) {
    j.open('{').key("channel").str(c.channel.name()).key("unit").str(c.channel.unit());
    j.key("before");
    gapJson(j, c.before);
    j.key("after");
    gapJson(j, c.after);
    j.key("closed_pct").number(c.closed_pct).close();
  }
  j.close();
}

void slicesJson(JsonWriter& j, const std::vector<SliceGap>& slices) {
  j.open('[');
  for (const SliceGap& s : slices) {
    j.open('{').key("label").str(s.label).key("channel").str(s.channel.name());
    j.key("t0_s").number(s.t0_s).key("t1_s").number(s.t1_s);
    j.key("rmse").number(s.rmse).key("n").count(s.n).close();
  }
  j.close();
}

void candidateJson(JsonWriter& j, const CandidateResult& c) {
  j.open('{');
  j.key("name").str(c.name).key("description").str(c.description);
  j.key("verdict").str(toString(c.verdict)).key("reason").str(c.reason);
  j.key("heldout_reduction_pct").number(c.heldout_reduction_pct).key("bic").number(c.bic);
  j.key("heldout_closed_pct").number(c.heldout_closed_pct);
  j.key("train_cost_before").number(c.train_cost_before).key("train_cost_after").number(c.train_cost_after);
  j.key("params").open('[');
  for (const ParamEstimate& p : c.params) {
    j.open('{').key("name").str(p.name).key("unit").str(p.unit);
    j.key("nominal").number(p.nominal).key("value").number(p.value).key("sigma").number(p.sigma);
    j.key("ci95").open('[', true).number(p.ci_lo).number(p.ci_hi).close();
    j.key("bounds").open('[', true).number(p.lower).number(p.upper).close();
    j.key("at_bound").boolean(p.at_bound).close();
  }
  j.close();
  j.key("correlated").strings(c.correlated);
  std::vector<std::string> harmed;
  for (const Channel& h : c.harmed) harmed.push_back(h.name());
  j.key("harmed").strings(harmed);
  j.key("effect_size").str(c.effect_size);
  j.key("heldout");
  channelGapsJson(j, c.heldout);
  j.close();
}

}  // namespace

std::string diagnosisJson(const DiagnosisResult& r) {
  JsonWriter j;
  j.open('{');
  j.key("schema").str("rotorbench-diagnosis/1");
  j.key("vehicle").str(r.vehicle);
  j.key("train_logs").strings(r.train_logs);
  j.key("holdout_logs").strings(r.holdout_logs);
  j.key("split").str(r.split).key("method").str(r.method).key("decided_by").str(r.decided_by);
  j.key("time_offset_s").number(r.time_offset_s);
  j.key("dominant_channel").str(r.dominantName());
  j.key("top_effect").optStr(r.top_effect);
  j.key("alternatives").strings(r.alternatives);
  j.key("motor_effect").optStr(r.motor_effect);
  j.key("findings").open('[');
  for (const auto& [group, name] : r.findings) j.open('{', true).key("group").str(group).key("candidate").str(name).close();
  j.close();
  j.key("summary").str(r.summary);
  j.key("nominal").open('[');
  for (const ChannelGap& c : r.nominal) {
    j.open('{').key("channel").str(c.channel.name()).key("unit").str(c.channel.unit());
    j.key("before");
    gapJson(j, c.before);
    j.close();
  }
  j.close();
  j.key("ranked").open('[');
  for (const CandidateResult& c : r.ranked) candidateJson(j, c);
  j.close();
  j.key("combination").strings(r.combination);
  j.key("combined");
  channelGapsJson(j, r.combined);
  j.key("by_regime");
  slicesJson(j, r.by_regime);
  j.key("worst_windows");
  slicesJson(j, r.worst_windows);
  j.key("by_band");
  slicesJson(j, r.by_band);
  j.key("seconds").number(r.seconds);
  j.close();
  return j.text();
}

}  // namespace rb::diag
