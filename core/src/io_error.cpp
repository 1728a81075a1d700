#include "rotorbench/io_error.hpp"

#include <fstream>

namespace rb {

std::string InputError::format(const std::string& file, long line, const std::string& key, const std::string& what) {
  std::string s;
  s.reserve(file.size() + key.size() + what.size() + 24);
  s.append(file);
  if (line > 0) s.append(":").append(std::to_string(line));
  s.append(": ");
  if (!key.empty()) s.append(key).append(": ");
  s.append(what);
  return s;
}

void checkFileSize(const std::string& path, std::size_t max_bytes, const std::string& what) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw InputError(path, 0, "", "cannot open file");
  const std::streamoff size = f.tellg();
  if (size < 0) throw InputError(path, 0, "", "cannot read file");
  if (static_cast<std::size_t>(size) > max_bytes)
    throw InputError(path, 0, "", "file is " + std::to_string(size >> 20) + " MiB, more than the " +
                                      std::to_string(max_bytes >> 20) + " MiB accepted for " + what);
}

}  // namespace rb
