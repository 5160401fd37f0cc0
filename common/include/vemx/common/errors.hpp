#pragma once
// Failures typed where the fault is known, so that every host maps one fault the same way: the server to
// one wire code (server/src/errors.cpp), the tools to one exit code (vemx/common/tool.hpp). Each derives from
// the standard exception code already catches, so a catch of std::invalid_argument still sees them.

#include <stdexcept>
#include <string>
#include <string_view>

namespace vemx {

/// A failure of `Base` (a standard exception) that names its field: what() is "field: reason".
template <typename Base>
class FieldError : public Base {
 public:
  FieldError(std::string_view field, std::string_view reason);
  const std::string& field() const noexcept { return field_; }
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string field_, reason_;
};
extern template class FieldError<std::invalid_argument>;  // both in errors.cpp
extern template class FieldError<std::runtime_error>;

/// A value that is not acceptable, named by its field: what() is "field: reason".
class InvalidArgument : public FieldError<std::invalid_argument> {
 public:
  using FieldError::FieldError;
};

/// A model whose architecture, hyperparameters or weights do not fit where it is asked for.
class IncompatibleModel : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

/// Something named that does not exist (a trial, a model, a tag, a world): what() is "field: reason".
class NotFound : public FieldError<std::runtime_error> {
 public:
  using FieldError::FieldError;
};

/// An operation the current state does not allow (the report of a trial that is still running).
class FailedPrecondition : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws InvalidArgument(field, reason) unless `ok`.
inline void require(bool ok, std::string_view field, std::string_view reason) {
  if (!ok) throw InvalidArgument(field, reason);
}

}  // namespace vemx
