"""bctoolkit.sim.contact."""
