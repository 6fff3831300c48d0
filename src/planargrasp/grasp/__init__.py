"""Grasp geometry: finger contacts, force closure and grasp plans.

Modules: contacts (outermost hits), closure (two-contact frictional closure), plans (validation).
"""

__all__: list[str] = []
