#pragma once
// `rotorbench log convert FILE --mapping M --out log.csv` (cmd_log.cpp): import an outside log
// through a mapping file (presets/logs/) into Log CSV v1.
#include <CLI/CLI.hpp>

namespace rbapp {

void addLogCommand(CLI::App& app);
bool logParsed();
int cmdLog();

}  // namespace rbapp
