#pragma once
// pivot::check — the one way configuration paths reject an input (docs/api-contract.md, "Bad
// input"): a std::invalid_argument (Python: ValueError) whose one-line message says where, which
// input, its value, what was expected and, when there is one, what to do:
//
//   pivot::mpc::Settings.horizon must be an integer in [1, 1000], got 0; hint: 10 steps ...
//   pivot::runtime::Controller::start(): sensors.joint_position[1] must be 7 finite ..., got [...]
//
// `where` names a settings struct (its fields follow after '.'), a function written with "()"
// (its arguments follow after ": "), or the argument itself ("images[1]"). Only configure time
// checks this way: the hot path (Controller::tick, PivotMpc::update and solve, DenseQp::solve)
// returns a status and never throws. Header-only, so that the header-only QP can use it too.

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace pivot {

/// The two range tests the settings' validate() functions share.
inline bool finite_positive(double v) noexcept { return std::isfinite(v) && v > 0.0; }
inline bool finite_non_negative(double v) noexcept { return std::isfinite(v) && v >= 0.0; }

/// Values as the messages print them: numbers with up to 6 significant digits ("0.035", "45",
/// "1e-09", "nan"), vectors as "[0.6, 0.4, 0.2]", strings quoted ('arm_left_ball').
inline std::string to_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", value);
  return buffer;
}
inline std::string to_text(long long value) { return std::to_string(value); }
inline std::string to_text(int value) { return std::to_string(value); }
inline std::string to_text(long value) { return std::to_string(value); }
inline std::string to_text(unsigned value) { return std::to_string(value); }
inline std::string to_text(unsigned long value) { return std::to_string(value); }
inline std::string to_text(bool value) { return value ? "true" : "false"; }
inline std::string to_text(std::string_view value) {
  std::string s = "'";
  s += value;
  return s + "'";
}
inline std::string to_text(const std::string& value) { return to_text(std::string_view(value)); }
inline std::string to_text(const char* value) { return to_text(std::string_view(value)); }
template <typename Derived>
std::string to_text(const Eigen::DenseBase<Derived>& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (i > 0) s += ", ";
    s += to_text(static_cast<double>(v.derived().coeff(i)));
  }
  return s + "]";
}

namespace detail {
/// Throws std::invalid_argument(message + "; hint: " + hint), the hint only when there is one.
[[noreturn]] inline void throw_with_hint(std::string message, std::string_view hint) {
  if (!hint.empty()) {
    message += "; hint: ";
    message += hint;
  }
  throw std::invalid_argument(message);
}

/// The message of a failed check(), built only when it fails.
[[noreturn]] inline void throw_check_failure(std::string_view where, std::string_view name,
                                             const std::string& value, std::string_view expected,
                                             std::string_view hint) {
  std::string message(where);
  if (!message.empty()) message += message.back() == ')' ? ": " : ".";
  message += name;
  message += " must be ";
  message += expected;
  message += ", got ";
  message += value;
  throw_with_hint(std::move(message), hint);
}
}  // namespace detail

/// Throws std::invalid_argument("<where>: <problem>[; hint: <hint>]"), for a problem that is no
/// single value out of range (a graph that is not a gait, an unknown name, an image that does
/// not fit its camera).
[[noreturn]] inline void throw_invalid_argument(std::string_view where, std::string_view problem,
                                                std::string_view hint = {}) {
  std::string message(where);
  message += ": ";
  message += problem;
  detail::throw_with_hint(std::move(message), hint);
}

/// Unless `ok`, throws std::invalid_argument
///   "<where>.<name> must be <expected>, got <value>[; hint: <hint>]"
/// (": " instead of '.' after a where that ends in ')'). `value` is printed by to_text().
template <typename T>
void check(bool ok, std::string_view where, std::string_view name, const T& value,
           std::string_view expected, std::string_view hint = {}) {
  if (!ok) detail::throw_check_failure(where, name, to_text(value), expected, hint);
}

}  // namespace pivot
