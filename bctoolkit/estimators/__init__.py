"""bctoolkit.estimators."""
