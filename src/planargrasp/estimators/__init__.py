"""Estimators of P(force closure | plan) and their result type.

Modules: mc (Monte Carlo), grid (exact grid), result (Estimate, intervals).
"""

__all__: list[str] = []
