"""Specific decoding errors: each bad payload says what was wrong with it."""

from __future__ import annotations


class PayloadError(ValueError):
    """A payload that failed validation. `reason` is a short stable code for counters."""

    reason = "invalid"

    def __init__(self, message: str, *, schema: str = "", field: str = "") -> None:
        super().__init__(message)
        self.schema = schema
        self.field = field


class MalformedPayload(PayloadError):
    reason = "malformed"


class UnknownSchema(PayloadError):
    reason = "unknown_schema"


class NewerMajorVersion(PayloadError):
    reason = "newer_major_version"


class UnexpectedSchema(PayloadError):
    """A valid message of another schema than the key carries."""

    reason = "unexpected_schema"


class MissingField(PayloadError):
    reason = "missing_field"


class WrongType(PayloadError):
    reason = "wrong_type"


class WrongShape(PayloadError):
    reason = "wrong_shape"


class NonFinite(PayloadError):
    reason = "non_finite"


class OutOfRange(PayloadError):
    reason = "out_of_range"
