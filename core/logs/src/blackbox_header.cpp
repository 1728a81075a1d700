// Betaflight blackbox session header ("Blackbox logging internals", section "Log header"): the
// "H name:value" lines, the frame definitions and the sampling, predictor and motor settings the
// frame decoder needs.
#include <algorithm>
#include <cstdlib>

#include "blackbox_internal.hpp"
#include "rotorbench/io/input_error.hpp"

namespace rb::alog::blackbox::detail {
namespace {

std::vector<std::string> splitComma(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t c = s.find(',', start);
    if (c == std::string::npos) {
      out.push_back(s.substr(start));
      break;
    }
    out.push_back(s.substr(start, c - start));
    start = c + 1;
  }
  return out;
}

std::vector<int> parseInts(const std::string& s) {
  std::vector<int> out;
  for (const std::string& t : splitComma(s)) out.push_back(std::atoi(t.c_str()));
  return out;
}

}  // namespace

void Decoder::warn(const std::string& w) {
  if (!warnings) return;
  if (warnings->size() < kMaxWarnings) {
    warnings->push_back(w);
  } else {
    ++warnings_dropped;
  }
}

void Decoder::parseHeader(std::uint64_t begin, std::uint64_t end) {
  hdr.end_offset = end;
  std::size_t pos = static_cast<std::size_t>(begin);
  const std::size_t e = static_cast<std::size_t>(end);
  bool data_found = false;
  while (pos < e) {
    const int c = buf[pos];
    if (c == 'H') {
      if (pos + 1 >= e || buf[pos + 1] != ' ') {
        pos += 2;
        continue;
      }
      const std::size_t line_start = pos + 2;
      std::size_t q = line_start;
      const std::size_t limit = std::min(e, line_start + kMaxHeaderLine);
      while (q < limit && buf[q] != '\n' && buf[q] != '\0') ++q;
      if (q >= e) {
        warn("offset " + std::to_string(pos) +
             ": header line truncated by the end of the file, expected '\\n'");
        pos = e;
        break;
      }
      if (buf[q] != '\n') {
        warn("offset " + std::to_string(pos) + ": malformed header line (no '\\n' within " +
             std::to_string(kMaxHeaderLine) + " bytes or a NUL byte), skipped");
        pos = q;
        continue;
      }
      std::string line(reinterpret_cast<const char*>(buf.data() + line_start), q - line_start);
      pos = q + 1;
      const std::size_t colon = line.find(':');
      if (colon == std::string::npos) continue;
      std::string name = line.substr(0, colon);
      std::string value = line.substr(colon + 1);
      headerLine(name, value);
      hdr.lines.emplace_back(std::move(name), std::move(value));
    } else if (isMarker(c)) {
      data_found = true;
      break;
    } else {
      ++pos;  // garbage before the first frame is skipped, as blackbox_decode does
    }
  }
  hdr.data_offset = pos;
  if (hdr.main.names.empty())
    throw InputError(path, static_cast<long>(pos), "Field I name",
                     data_found ? "header has no main frame field definitions"
                                : "header truncated before the main frame field definitions");
  if (!data_found && pos >= e)
    warn("offset " + std::to_string(pos) + ": session ends in the header, no data frames");
  finishDefs();
}

FrameDef* Decoder::defFor(char k) {
  switch (k) {
    case 'I':
      return &hdr.main;
    case 'P':
      return &hdr.inter;
    case 'S':
      return &hdr.slow;
    case 'G':
      return &hdr.gps;
    case 'H':
      return &hdr.gpshome;
    default:
      return nullptr;
  }
}

void Decoder::headerLine(const std::string& name, const std::string& value) {
  if (name.rfind("Field ", 0) == 0 && name.size() > 7) {
    FrameDef* d = defFor(name[6]);
    if (!d) return;
    const std::string what = name.substr(7);
    if (what == " name" || what == "name") {
      d->names = splitComma(value);
      if (d->names.size() > kMaxFields) d->names.resize(kMaxFields);
      if (name[6] == 'I') hdr.inter.names = d->names;
    } else if (what == " signed" || what == "signed") {
      d->is_signed = parseInts(value);
      if (name[6] == 'I') hdr.inter.is_signed = d->is_signed;
    } else if (what == " predictor" || what == "predictor") {
      d->predictor = parseInts(value);
    } else if (what == " encoding" || what == "encoding") {
      d->encoding = parseInts(value);
    }
    return;
  }
  if (name == "I interval") {
    hdr.i_interval = std::max(1, std::atoi(value.c_str()));
  } else if (name == "P interval") {
    // Only the "num/denom" form sets the P-frame sampling; Betaflight 4.x writes a plain
    // number (and "P ratio"), which blackbox_decode ignores.
    const std::size_t slash = value.find('/');
    if (slash != std::string::npos) {
      hdr.p_num = std::atoi(value.c_str());
      hdr.p_denom = std::atoi(value.c_str() + slash + 1);
      if (hdr.p_denom < 1) hdr.p_denom = 1;
    }
  } else if (name == "Data version") {
    hdr.data_version = std::atoi(value.c_str());
  } else if (name == "minthrottle") {
    hdr.minthrottle = std::atoi(value.c_str());
    hdr.motor_low = hdr.minthrottle;
  } else if (name == "vbatref") {
    hdr.vbatref = std::atoi(value.c_str());
  } else if (name == "motorOutput") {
    hdr.motor_low = std::atoi(value.c_str());
  }
}

void Decoder::normalise(FrameDef& d) {
  const std::size_t n = d.names.size();
  d.is_signed.resize(n, 0);
  d.predictor.resize(n, 0);
  d.encoding.resize(n, kEncNull);
}

void Decoder::finishDefs() {
  for (FrameDef* d : {&hdr.main, &hdr.inter, &hdr.slow, &hdr.gps, &hdr.gpshome}) normalise(*d);
  for (std::size_t i = 0; i < hdr.main.names.size(); ++i)
    if (hdr.main.names[i] == "motor[0]") idx_motor0 = static_cast<int>(i);
  for (std::size_t i = 0; i < hdr.gps.names.size(); ++i)
    if (hdr.gps.names[i] == "time") idx_gps_time = static_cast<int>(i);
  for (std::size_t i = 0; i < hdr.gpshome.names.size(); ++i) {
    if (hdr.gpshome.names[i] == "GPS_home[0]") idx_home[0] = static_cast<int>(i);
    if (hdr.gpshome.names[i] == "GPS_home[1]") idx_home[1] = static_cast<int>(i);
  }
  // Home-coordinate predictors come in lat/lon pairs with the same id; the second of a pair
  // predicts from GPS_home[1].
  for (std::size_t i = 1; i < hdr.gps.predictor.size(); ++i)
    if (hdr.gps.predictor[i - 1] == kPredHomeCoord && hdr.gps.predictor[i] == kPredHomeCoord)
      hdr.gps.predictor[i] = kPredHomeCoord1;
  const std::size_t n = hdr.main.names.size();
  for (auto& r : ring) r.assign(n, 0);
  out_tmp.assign(std::max<std::size_t>(n, 8), 0);
  slow_tmp.assign(hdr.slow.names.size() + 8, 0);
  gps_tmp.assign(hdr.gps.names.size() + 8, 0);
  home_tmp.assign(hdr.gpshome.names.size() + 8, 0);
  home_valid.assign(hdr.gpshome.names.size() + 8, 0);
}

}  // namespace rb::alog::blackbox::detail
