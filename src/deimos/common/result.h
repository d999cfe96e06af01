#pragma once
/// @file
/// Result<T>: a value or an Error a user can act on (tier 1 of the error policy in
/// docs/style: untrusted input never throws or aborts, it returns one of these).

#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace deimos {

/// What kind of failure an Error is; the message says the rest.
enum class ErrorCode {
  kInvalidInput,  ///< the input is malformed or inconsistent (bad XML, unknown link, NaN ...)
  kNotFound,      ///< a file, package, link or joint does not exist
  kIo,            ///< reading or writing failed
  kUnsupported,   ///< valid input that this code cannot handle (e.g. a planar joint in KDL)
  kUnavailable,   ///< a server (the episode database) cannot be reached now; trying again may work
};

/// A failure: a code and a message naming the file, line or field, e.g.
/// `robot.urdf:12: joint 'elbow' references unknown link 'forearm'`.
struct Error {
  ErrorCode code = ErrorCode::kInvalidInput;
  std::string message;
};

/// Either a T or an Error. Cheap to move; `value()` on an error throws std::logic_error
/// (a caller bug: check `ok()` first).
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}          // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}      // NOLINT: implicit by design

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  const T& value() const& { Check(); return std::get<0>(v_); }
  T& value() & { Check(); return std::get<0>(v_); }
  T&& value() && { Check(); return std::get<0>(std::move(v_)); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

  /// The error; throws std::logic_error if this holds a value.
  const Error& error() const {
    if (ok()) throw std::logic_error("Result::error() called on a value");
    return std::get<1>(v_);
  }

 private:
  void Check() const {
    if (!ok()) throw std::logic_error("Result::value() called on an error: " + std::get<1>(v_).message);
  }
  std::variant<T, Error> v_;
};

/// Success or an Error, for operations without a value.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT: implicit by design
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

/// Shorthand for an invalid-input Error with `message`.
inline Error InvalidInput(std::string message) { return {ErrorCode::kInvalidInput, std::move(message)}; }
/// Shorthand for a not-found Error with `message`.
inline Error NotFound(std::string message) { return {ErrorCode::kNotFound, std::move(message)}; }

}  // namespace deimos
