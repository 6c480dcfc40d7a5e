#pragma once
// Expected failures travel as values: Result<T> holds either a T or an Error with a stable code
// and a short human message (STYLE.md "Errors"). Exceptions are for start-up/config edges only.
#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace fluocast::core {

enum class ErrorCode {
  kInvalidArgument,   // a parameter or message field out of range / NaN
  kNotFound,          // file, dataset, session or view does not exist
  kPermissionDenied,  // role or path policy refuses the action
  kUnsupported,       // a valid file or request we cannot handle (yet)
  kCorruptData,       // truncated or inconsistent file contents
  kResourceExhausted, // a size or memory limit would be exceeded
  kIo,                // the operating system refused a read or write
  kGpu,               // GL/EGL failure
  kInternal,          // a bug: logged with detail, reported briefly
  kCancelled,
};

const char* error_code_name(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : state_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Error error) : state_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(state_); }
  explicit operator bool() const { return ok(); }

  T& value() & { assert(ok()); return std::get<T>(state_); }
  const T& value() const& { assert(ok()); return std::get<T>(state_); }
  T&& value() && { assert(ok()); return std::get<T>(std::move(state_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  const Error& error() const { assert(!ok()); return std::get<Error>(state_); }

 private:
  std::variant<T, Error> state_;
};

// Result<void>: success or an Error.
template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { assert(!ok_); return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

using Status = Result<void>;

inline Error make_error(ErrorCode code, std::string message) { return Error{code, std::move(message)}; }

}  // namespace fluocast::core
