// Result type for fallible calls on hot paths and in libraries (DESIGN.md: std::expected,
// exceptions only at the edges). Any thread.
#pragma once

#include <expected>
#include <string>
#include <utility>

namespace cdpr {

/// An error with a one-line, user-readable reason.
struct Error {
  std::string message;
};

template <class T>
using Result = std::expected<T, Error>;

/// Shorthand for returning an error: `return fail("cable 3 too short");`
inline std::unexpected<Error> fail(std::string message) {
  return std::unexpected<Error>(Error{std::move(message)});
}

}  // namespace cdpr
