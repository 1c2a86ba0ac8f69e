"""bctoolkit.geometry."""
