"""Pose metrics (ADD, ADD-S, d_t, d_R, symmetry-aware rotation error) and insertion results."""

from bctoolkit.metrics.pose_errors import (  # noqa: E402,F401
    add,
    add_s,
    pose_errors,
    rotation_error,
    symmetric_rotation_error,
    translation_error,
)
