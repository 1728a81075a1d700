#pragma once
// Text files: writing the ones Rotorbench produces (preset fragments, reports, plot tables) so
// that a failure never leaves a half-written file where a good one was, and the trimming of the
// cells and values read from them.
#include <string>

namespace rb {

/// Write text via a temporary file and a rename, so that an existing file is never left
/// half-written. Throws InputError naming the path if it cannot.
void writeFileAtomically(const std::string& path, const std::string& text);

/// s without its leading and trailing white space (space, tab, CR, LF, VT, FF).
std::string trimmed(const std::string& s);

}  // namespace rb
