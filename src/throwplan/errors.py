"""The package's single exception hierarchy.

Every error a user can cause derives from :class:`ThrowplanError`, so a caller (and the
CLI) can catch one type. Messages name the offending field, the bad value and what is
allowed; the same facts travel as attributes (``field``, ``value``, ``allowed``), so a
program can react without parsing the message.
"""

from __future__ import annotations

import importlib
from typing import Any


class ThrowplanError(Exception):
    """Base class of every error raised on purpose by throwplan.

    Attributes:
        field: The input field at fault (e.g. ``"rate_hz"``, ``"joints[3].mdh.a_m"``), or None.
        value: The offending value, or None.
        allowed: What would have been accepted, in words, or None.
    """

    def __init__(self, message: str, *, field: str | None = None, value: Any = None,
                 allowed: str | None = None):
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed


class InputError(ThrowplanError, ValueError):
    """A user-supplied value is malformed (wrong shape, NaN, out of its allowed range)."""


class RobotDescriptionError(InputError):
    """A robot description (YAML file or in-memory mapping) failed validation."""


class UnsupportedKinematicsError(ThrowplanError):
    """The arm's geometry is outside what the analytic solver handles."""


class KnowledgeBaseError(ThrowplanError):
    """A knowledge base file is corrupt, foreign, of another problem, or not writable."""


class UntrackablePlanError(ThrowplanError):
    """The plan's accelerations leave no room for feedback within eq. (11)'s bounds."""


class MissingDependencyError(ThrowplanError, ImportError):
    """An optional dependency is not installed; the message names the extra that brings it.

    Attributes:
        package: The module that could not be imported.
        extra: The ``throwplan`` extra that installs it.
    """

    def __init__(self, package: str, extra: str, purpose: str):
        super().__init__(f"{purpose} needs {package}: pip install \"throwplan[{extra}]\"",
                         field=None, value=package, allowed=f"throwplan[{extra}]")
        self.package = package
        self.extra = extra


def require(module: str, extra: str, purpose: str):
    """Import an optional dependency, or raise :class:`MissingDependencyError`."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(module.split(".")[0], extra, purpose) from None


def enum_member(kind, value, field: str):
    """``value`` as a member of the enum ``kind`` (a member or its value), or
    :class:`InputError` naming ``field`` and listing the allowed values."""
    if isinstance(value, kind):
        return value
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(str(member.value) for member in kind)
        raise InputError(f"{field} = {value!r}; allowed: {allowed}", field=field, value=value,
                         allowed=allowed) from None
