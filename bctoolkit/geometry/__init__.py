"""bctoolkit.geometry: peg/hole geometry plugins (registry kind ``geometry``).

Build with ``bctoolkit.core.config.build("geometry", {"kind": "rectangle_teeth"})``; the
kinds are ``rectangle``, ``ellipse``, ``rectangle_teeth``, ``ellipse_teeth``, ``arch`` and
``polygon`` (see :mod:`bctoolkit.geometry.profiles` and docs/architecture.md "Geometry API").
"""
