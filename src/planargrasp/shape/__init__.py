"""Shapes: silhouettes and point lists to closed cubic B-splines.

Modules: images (read, clean, blur), contour (boundary chain), outlines (point lists, analytic
shapes), spline (ClosedBSpline), classes (load and align a class), synthetic (built-in classes).
"""

__all__: list[str] = []
