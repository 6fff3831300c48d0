"""Uncertainty: distributions over shapes and execution noise on the finger directions.

Modules: shapes (finite ShapeSet), affine_space, matching, pca (continuous models), noise.
"""

__all__: list[str] = []
