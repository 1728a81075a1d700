// read_log: every log format the project reads, through rb::alog::importAnyLog.
#include <pybind11/stl.h>

#include "bindings.hpp"

#include "rotorbench/logs/channel_map.hpp"

namespace rbpy {

namespace {

py::dict readLog(const std::string& path, const std::string& mapping, int session, const std::string& vehicle) {
  rb::ImportedLog im;
  rb::LogTiming timing;
  {
    py::gil_scoped_release nogil;
    rb::alog::MapOptions mo;
    mo.mapping = mapping;
    mo.session = session;
    mo.vehicle = vehicle;
    im = rb::alog::importAnyLog(path, mo);
    timing = rb::logTiming(im.log);
  }
  const rb::LogData& d = im.log;
  py::dict cols;
  // File order first, then the channels an import adds beyond them (e.g. x_mocap of a joined file).
  for (const std::string& c : d.columns)
    if (d.has(c)) cols[py::str(c)] = toArray(d.col(c));
  for (const auto& [name, v] : d.data)
    if (!cols.contains(name)) cols[py::str(name)] = toArray(v);
  py::dict meta, params;
  for (const auto& [k, v] : d.meta) meta[py::str(k)] = v;
  for (const auto& [k, v] : im.log_params) params[py::str(k)] = v;
  py::dict out;
  out["columns"] = cols;
  out["file"] = d.file.empty() ? path : d.file;
  out["mapping"] = im.mapping;
  out["vehicle"] = im.vehicle;
  out["notes"] = im.notes;
  out["log_params"] = params;
  out["meta"] = meta;
  out["ignored_columns"] = d.ignored_columns;
  out["rows"] = d.rows;
  out["source_rows"] = im.source_rows;
  out["dropped_rows"] = im.dropped_rows;
  out["duration_s"] = timing.duration_s;
  out["rate"] = timing.rate_Hz;
  out["joined_file"] = im.joined_file;
  return out;
}

}  // namespace

void bindLogs(py::module_& m) {
  m.def("_read_log", &readLog, py::arg("path"), py::arg("mapping"), py::arg("session"), py::arg("vehicle"));
}

}  // namespace rbpy
