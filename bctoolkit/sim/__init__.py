"""bctoolkit.sim."""
