// Internal to the mapped CSV import (log_import*.cpp): the channel names a mapping may target
// and the mapping file as read (log_import_mapping.cpp), which the import applies
// (log_import.cpp). Public interface: io/log_import.hpp.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "rotorbench/io/log_import.hpp"

namespace rb::detail {

enum class Kind { Time, Voltage, Throttle, Rate, Force, QuatComp, Angle, Length, Speed, Accel };

struct ChannelName {
  std::string base;  // "w", "qx", "vbat", ...
  int motor = 0;     // 1..8 for per-motor families
  std::string tag;   // "" or the reference tag ("mocap" in x_mocap)
  Kind kind = Kind::Time;
  std::string str() const { return base + (motor ? std::to_string(motor) : "") + (tag.empty() ? "" : "_" + tag); }
};

// Rank of a channel base in the canonical column order (Log CSV v1 order, io/log_csv.hpp).
int baseRank(const std::string& b);
bool parseChannel(const std::string& name, ChannelName* out);

// SI value = (raw * scale + offset) * a + b.
struct Affine {
  double a = 1.0, b = 0.0;
};

struct ChannelSpec {
  std::string key;     // mapping key as written ("w1" in the log's numbering, "quat" for a 4-column q)
  ChannelName name;    // target channel (motor renumbered)
  std::string column;  // source column by name, or
  int index = 0;       // 1-based source column index
  double scale = 1.0, offset = 0.0;
  Affine unit;
  long line = 0;
};

struct SourceSpec {
  std::string section;  // "channels" or "join.channels", for errors
  bool header = true;
  WorldFrame world = WorldFrame::NED;
  BodyFrame body = BodyFrame::FRD;
  std::string quaternion_order = "wxyz";
  std::vector<ChannelSpec> channels;  // channels[0] is t
};

struct Mapping {
  std::string file;
  std::string vehicle;
  std::size_t skip_rows = 0;
  std::vector<std::string> drop_keys;  // mapping keys whose raw cells the drop rule tests
  bool drop_all = false;
  bool origin_first = false;
  SourceSpec main;
  bool has_join = false;
  std::string join_pattern;
  long join_line = 0;
  double join_max_gap_s = std::numeric_limits<double>::infinity();
  SourceSpec join;
};

Mapping readMapping(const std::string& path);

}  // namespace rb::detail
