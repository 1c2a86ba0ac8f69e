"""bctoolkit.experiments."""
