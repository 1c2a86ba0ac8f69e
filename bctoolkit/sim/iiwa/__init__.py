"""bctoolkit.sim.iiwa: the Drake "real world" of every experiment.

- ``models/iiwa14.sdf``: KUKA LBR iiwa 14 R820 written from its public kinematic parameters
  (no ``package://drake_models`` download), joint/speed/torque limits, approximate inertias,
  cylinder visuals, capsule collisions.
- :mod:`.world` (``IiwaWorld``): plant + scene graph (VTK/EGL renderer) + ATI-like F/T sensor
  welded at the flange (its weld reaction is the F/T reading) + peg + wrist camera frame + table
  + hole block at the TRUE pose; IK, kinematic moves, simulated segments with a monitor
  (NaN and wall-clock guards), depth rendering, ground-truth contacts.
- :mod:`.controller`: the Cartesian impedance controller (a ``LeafSystem``).
- :mod:`.config`: physics, controller, insertion and hardware parameters (pydantic).

The adapter in :mod:`bctoolkit.sim.adapter` (plugin ``drake_iiwa``) wraps the world behind the
``RobotAdapter`` interface with the sensor models of :mod:`bctoolkit.sim.noise`; recordings
and replay are in :mod:`bctoolkit.sim.replay`; scripted runs in :mod:`bctoolkit.sim.scripted`.
Estimators never import this package (the world is not the model).
"""
