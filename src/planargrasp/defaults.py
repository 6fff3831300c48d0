"""The defaults that every function and subcommand shares, stated once.

Imported by the library's signatures and by the command line's options (it imports nothing, so
the command line's start-up does not pay for NumPy to show them).
"""

from __future__ import annotations

__all__ = [
    "DEFAULT_CONTACT_SEPARATION",
    "DEFAULT_MU",
    "DEFAULT_RESOLUTION",
    "DEFAULT_TOP",
    "DEFAULT_VARIANCE",
]

DEFAULT_RESOLUTION = 180  # directions per finger on the grid (2 degrees)
DEFAULT_VARIANCE = 0.05  # rad**2 per finger direction (the paper's)
DEFAULT_MU = 1.0  # Coulomb friction coefficient (the paper's)
DEFAULT_TOP = 5  # plans returned by the planner and listed by `best`
DEFAULT_CONTACT_SEPARATION = 0.05  # top plans' contacts apart, in typical-shape diameters
