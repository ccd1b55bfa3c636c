#pragma once

namespace pivot {

/// The library's version, "MAJOR.MINOR.PATCH", as set in the top-level CMakeLists.txt.
const char* version() noexcept;

}  // namespace pivot
