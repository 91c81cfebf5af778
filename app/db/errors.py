"""Errors raised by persistence functions; the API maps each to one HTTP status."""

from __future__ import annotations


class NotFound(LookupError):
    """A named thing does not exist (404)."""


class Conflict(ValueError):
    """The request is valid but not in the current state (409)."""


class Invalid(ValueError):
    """The request's content is wrong (422)."""


class Forbidden(PermissionError):
    """Authenticated, but not allowed (403)."""
