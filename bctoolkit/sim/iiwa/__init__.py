"""bctoolkit.sim.iiwa."""
