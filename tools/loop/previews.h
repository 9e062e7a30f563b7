#pragma once
// Preview images for people to look at: false-colour depth and instance ids.
#include <filesystem>

#include "sim/frame.h"

namespace testbed {

// Writes {stem}_rgb.png, {stem}_depth.png (turbo-like colour map, black = invalid,
// range printed in the file name's companion JSON) and {stem}_ids.png to `dir`.
void WritePreviews(const Frame& frame, const std::filesystem::path& dir, const std::string& stem);

}  // namespace testbed
