"""bctoolkit.geometry: peg/hole geometry plugins (registry kind ``geometry``).

Build with ``bctoolkit.core.config.build("geometry", {"kind": "rectangle_teeth"})``; the
kinds are ``rectangle``, ``ellipse``, ``rectangle_teeth``, ``ellipse_teeth``, ``arch`` and
``polygon`` (see :mod:`bctoolkit.geometry.profiles` and docs/architecture.md "Geometry API").

A user part without code, in an episode YAML (metres)::

    scenario:
      geometry:
        kind: polygon
        label: my_part
        outline: [[0, 0], [0.03, 0], [0.03, 0.012], [0.012, 0.012], [0.012, 0.025], [0, 0.025]]
        clearance: 0.0005
        chamfer: 0.0005            # optional 45° rim chamfer
        hole_mesh_file: part.obj   # optional: rendered instead of the extruded block

or ``--set 'scenario.geometry={kind: polygon, outline: [[0,0],[0.02,0],[0,0.02]]}'``.

Modules: ``planar`` (polygon validation, mitred offsets, 2-D distances), ``meshes``
(watertight trimesh meshes, OBJ with normals, exact mesh distance, surface sampling),
``convex`` (exact convex decomposition for Drake point contact), ``symmetry`` (C_n groups),
``base`` (the shared geometry class), ``profiles`` (the registered plugins).
"""
