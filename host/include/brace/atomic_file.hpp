// Writing a user's output file atomically (temp file in the same folder, then rename), and the
// checksum that versioned brace files (background model, calibration) carry to detect corruption.
#pragma once

#include <cstdint>
#include <string>

namespace brace::calib {

// Writes bytes to path via "<path>.tmp.<pid>" + rename; on any failure the temp file is removed,
// path is left as it was, and std::runtime_error says what failed and why.
void write_file_atomic(const std::string &path, const std::string &bytes);

// FNV-1a 64-bit hash of text, as 16 lowercase hex digits.
std::string fnv1a64_hex(const std::string &text);

// "%.17g" of v: the text that reads back as exactly v (used for canonical checksummed fields).
std::string exact_number(double v);

} // namespace brace::calib
