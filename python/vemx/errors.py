"""The server's refusals as exceptions: one class per error code of PROTOCOL.md §9, each a VemxError carrying
the code and the server's message; and the client's own failures."""
from . import vemx_pb2 as wire


class VemxError(Exception):
    """An Error the server sent: `code` (a wire.ErrorCode number), `code_name` ("NOT_FOUND") and `message`
    (for people: it names the field and the reason; switch on the class or the code)."""

    code = wire.ERROR_CODE_UNSPECIFIED

    def __init__(self, message, code=None):
        if code is not None:
            self.code = code
        self.message = message
        names = {v: n for n, v in wire.ErrorCode.items()}
        self.code_name = names.get(self.code, f"error code {self.code}")
        super().__init__(f"{self.code_name}: {message}")


class TruncatedFrame(VemxError):
    code = wire.TRUNCATED_FRAME


class FrameTooLarge(VemxError):
    code = wire.FRAME_TOO_LARGE


class NotAnEnvelope(VemxError):
    code = wire.NOT_AN_ENVELOPE


class UnknownMessage(VemxError):
    code = wire.UNKNOWN_MESSAGE


class VersionMismatch(VemxError):
    code = wire.VERSION_MISMATCH


class HelloRequired(VemxError):
    code = wire.HELLO_REQUIRED


class Unauthenticated(VemxError):
    code = wire.UNAUTHENTICATED


class InvalidArgument(VemxError):
    code = wire.INVALID_ARGUMENT


class NotFound(VemxError):
    code = wire.NOT_FOUND


class ChecksumMismatch(VemxError):
    code = wire.CHECKSUM_MISMATCH


class IncompatibleModel(VemxError):
    code = wire.INCOMPATIBLE_MODEL


class QueueFull(VemxError):
    code = wire.QUEUE_FULL


class FailedPrecondition(VemxError):
    code = wire.FAILED_PRECONDITION


class ShuttingDown(VemxError):
    code = wire.SHUTTING_DOWN


class Internal(VemxError):
    code = wire.INTERNAL


class AlreadyExists(VemxError):
    code = wire.ALREADY_EXISTS


class TlsRequired(VemxError):
    code = wire.TLS_REQUIRED


class IdleTimeout(VemxError):
    code = wire.IDLE_TIMEOUT


ERROR_CLASSES = {cls.code: cls for cls in VemxError.__subclasses__()}


def error_from(error):
    """The exception for a wire.Error; a code newer than this module is a plain VemxError with its number."""
    return ERROR_CLASSES.get(error.code, VemxError)(error.message, error.code)


class TransferError(Exception):
    """A file that did not arrive whole: chunks out of order, a size or SHA-256 other than its header's."""


class ConnectionClosed(ConnectionError):
    """The server closed the connection (without an Error saying why)."""
