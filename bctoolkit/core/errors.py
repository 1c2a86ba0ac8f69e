"""Typed errors. Every error a user can cause names the field, the value and the fix.

The CLI catches :class:`BctoolkitError` and prints its message without a traceback.
"""

from __future__ import annotations


class BctoolkitError(Exception):
    """Base class of all errors raised on purpose by bctoolkit."""


class ConfigError(BctoolkitError, ValueError):
    """A configuration value is missing, malformed or of the wrong type."""


class UnknownPluginError(ConfigError, KeyError):
    """A plugin name is not registered for its kind."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


class ObservationError(BctoolkitError, ValueError):
    """An observation or action container got NaN/inf, a wrong shape or a wrong dtype."""


class GeometryError(BctoolkitError, ValueError):
    """A geometry (polygon, mesh, clearance) is invalid."""


class SimulationError(BctoolkitError, RuntimeError):
    """The world simulation failed (divergence, NaN state, wall-clock guard)."""


class WorkspaceError(BctoolkitError, ValueError):
    """A target pose is outside the reachable workspace or inverse kinematics failed."""


class NotAvailableError(BctoolkitError):
    """A feature needs machinery that is not installed or not built yet."""
