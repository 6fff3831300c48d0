"""Planning: approach centers, closing partners, labelled maps and best plans.

Modules: centers, partners, maps.
"""

__all__: list[str] = []
