"""planargrasp: probability of force closure for two-finger grasps of planar objects.

Implements Christopoulos & Schrater, "Handling shape and contact location uncertainty in
grasping two-dimensional planar objects" (IROS 2007), and goes past it.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("planargrasp")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = ["__version__"]
