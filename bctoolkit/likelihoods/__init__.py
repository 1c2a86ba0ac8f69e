"""bctoolkit.likelihoods."""
