"""bctoolkit.sim.render."""
