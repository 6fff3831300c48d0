"""Estimators of P(force closure | plan) and their result types.

Modules: ``mc`` (Monte Carlo), ``grid`` (exact grid), ``gridmap`` (`GridMap`),
``multicenter`` (grid maps at many centers), ``metrics`` (metrics beyond closure),
``result`` (`Estimate`), ``intervals`` (two-stage confidence intervals).
"""

import lazy_loader as _lazy

# The public names are those of __init__.pyi, each imported from its module on first use.
__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
