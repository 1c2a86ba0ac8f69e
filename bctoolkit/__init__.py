"""bctoolkit: BayesContact uncertain pose estimation for contact-rich manipulation.

Importing the package is cheap: heavy dependencies (pydrake, gtsam, open3d, moderngl) are
imported inside the modules/functions that need them.
"""

__version__ = "0.1.0"
