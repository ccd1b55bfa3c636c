#pragma once
// Small helpers shared by the C++ tests.
#include <functional>
#include <stdexcept>
#include <string>

namespace pivot::test {

/// The message of the std::invalid_argument that f throws, or "<no exception>".
inline std::string throw_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "<no exception>";
}

}  // namespace pivot::test
