#include "rotorbench/io/text_file.hpp"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <system_error>

#include "rotorbench/io/input_error.hpp"

namespace rb {

void writeFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw InputError(path, 0, "", "cannot write file");
    f << text;
    f.flush();
    if (!f) throw InputError(path, 0, "", "write failed (disk full?)");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path, 0, "", "cannot replace file: " + ec.message());
}

std::string trimmed(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

}  // namespace rb
