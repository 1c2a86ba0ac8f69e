"""bctoolkit.policies."""
