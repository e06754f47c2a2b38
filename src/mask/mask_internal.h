// Checks shared by the mask stages. Each stage is public and testable on its own, so each
// one checks its own inputs rather than trusting BuildMask to have done it: a size
// mismatch would otherwise read past a buffer instead of failing with a message.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace selmlt::mask_detail {

inline void RequireSize(const char* function, const char* what, size_t got, size_t want) {
  if (got != want)
    throw std::invalid_argument(std::string(function) + ": " + what + " has " + std::to_string(got) +
                                " entries, expected " + std::to_string(want));
}

inline void RequireDimensions(const char* function, int width, int height) {
  if (width < 0 || height < 0)
    throw std::invalid_argument(std::string(function) + ": negative image size " + std::to_string(width) +
                                "x" + std::to_string(height));
}

}  // namespace selmlt::mask_detail
