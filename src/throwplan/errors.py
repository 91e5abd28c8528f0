"""The package's single exception hierarchy.

Every error a user can cause derives from :class:`ThrowplanError`, so a caller (and the
CLI) can catch one type. Messages name the offending field, the bad value and what is
allowed.
"""


class ThrowplanError(Exception):
    """Base class of every error raised on purpose by throwplan."""


class InputError(ThrowplanError, ValueError):
    """A user-supplied value is malformed (wrong shape, NaN, out of its allowed range)."""


class RobotDescriptionError(InputError):
    """A robot description (YAML file or in-memory mapping) failed validation."""


class UnsupportedKinematicsError(ThrowplanError):
    """The arm's geometry is outside what the analytic solver handles."""
