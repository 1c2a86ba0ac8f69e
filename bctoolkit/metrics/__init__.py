"""Pose metrics (ADD, ADD-S, d_t, d_R, symmetry-aware rotation error) and insertion results."""
