"""Reporting: figures and the paper's experiments end to end.

Modules: plot (single panels), figures (composites), claims, reproduce (report.md).
"""

__all__: list[str] = []
