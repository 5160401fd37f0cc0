#pragma once
// The server's typed failures, and the one place a failure becomes a wire code: wire_code() (errors.cpp).
// A failure is thrown as the type that says what went wrong, where that is known (the trial manager knows a
// world is unknown, the request handler that a chunk came out of order); the request handler catches every
// failure of a request and answers it with wire_code()'s code and the failure's message. The general types
// (InvalidArgument naming the field, IncompatibleModel, NotFound, FailedPrecondition) are vemx_common's, so
// that the libraries below the server can throw them too; these are the protocol's own.

#include <stdexcept>
#include <string>
#include <string_view>

#include "vemx.pb.h"
#include "vemx/common/errors.hpp"

namespace vemx::server {

/// A failure of the protocol's own: it carries its wire code. Throw one of the types below.
class ProtocolError : public std::runtime_error {
 public:
  ProtocolError(wire::ErrorCode code, const std::string& what) : std::runtime_error(what), code_(code) {}
  wire::ErrorCode code() const noexcept { return code_; }

 private:
  wire::ErrorCode code_;
};

/// One type per wire code, so that a handler can catch one of them; what() is the message the client gets.
template <wire::ErrorCode Code>
class ServerError : public ProtocolError {
 public:
  explicit ServerError(const std::string& what) : ProtocolError(Code, what) {}
};

/// A request before Hello, or a second Hello.
using HelloRequired = ServerError<wire::HELLO_REQUIRED>;
/// A Hello that offers no protocol version this server speaks (the connection closes after the answer).
using VersionMismatch = ServerError<wire::VERSION_MISMATCH>;
/// An Envelope with no body, a body this server does not know, or one only a server sends.
using UnknownMessage = ServerError<wire::UNKNOWN_MESSAGE>;
/// An operation that needs the server's token, on a connection whose Hello did not give it.
using Unauthenticated = ServerError<wire::UNAUTHENTICATED>;
/// Uploaded bytes that do not hash to the sha256 their UploadModel declared.
using ChecksumMismatch = ServerError<wire::CHECKSUM_MISMATCH>;
/// A trial refused because the queue of trials waiting for a worker is at its bound.
using QueueFull = ServerError<wire::QUEUE_FULL>;
/// A trial refused because the server is stopping.
using ShuttingDown = ServerError<wire::SHUTTING_DOWN>;
/// A name that is already taken (a memory's): what() is "field: reason".
using AlreadyExists = ServerError<wire::ALREADY_EXISTS>;
/// A server fault whose message the client should see (a valid upload the store failed to keep, a stored
/// file that no longer matches its hash). Any failure not typed at all is a server fault too.
using Internal = ServerError<wire::INTERNAL>;

/// The protocol's code for a failure (PROTOCOL.md §9), by its type:
///   proto::FrameError                   its own code (TRUNCATED_FRAME, FRAME_TOO_LARGE, NOT_AN_ENVELOPE)
///   a ProtocolError (UnknownMessage, VersionMismatch, HelloRequired, Unauthenticated, ChecksumMismatch,
///   QueueFull, ShuttingDown, AlreadyExists, Internal) its code
///   IncompatibleModel                   INCOMPATIBLE_MODEL
///   InvalidArgument, std::invalid_argument (the libraries' convention for a refused value) INVALID_ARGUMENT
///   NotFound                            NOT_FOUND
///   FailedPrecondition                  FAILED_PRECONDITION
///   anything else (model_store::StoreError, std::runtime_error, std::bad_alloc, ...) INTERNAL
wire::ErrorCode wire_code(const std::exception& failure) noexcept;

}  // namespace vemx::server
