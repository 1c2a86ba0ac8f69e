"""Config presets: a partial episode config (e.g. ``configs/presets/paper.yaml``, the paper as
written) layered over an episode or a sweep variant.

Order of the layers: defaults -> episode file (or the sweep's base + ``episode:``) -> preset ->
the variant's own keys -> ``--set``. ``bctoolkit run CONFIG --preset PRESET`` and a sweep
variant's ``preset: PATH`` (relative to the sweep file) both use :func:`load_preset`.
"""

from __future__ import annotations

import json
from pathlib import Path

from bctoolkit.core.config import load_yaml, merge_layers
from bctoolkit.core.errors import ConfigError

__all__ = ["load_preset", "apply_preset", "preset_overrides"]


def load_preset(path: str | Path, base_dir: str | Path | None = None) -> dict:
    """The preset mapping of the YAML file ``path`` (relative to ``base_dir`` if given)."""
    p = Path(path)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    if not p.is_file():
        raise ConfigError(f"preset {str(path)!r}: no such file ({p}); give a preset YAML such "
                          "as configs/presets/paper.yaml (a sweep's preset: path is relative "
                          "to the sweep file)")
    data = load_yaml(p)
    for key in ("seed", "name"):
        if key in data:
            raise ConfigError(f"preset {p}: it sets {key!r}, which belongs to the episode or "
                              "the sweep; remove it from the preset")
    return data


def apply_preset(data: dict, preset: dict) -> dict:
    """``data`` with the preset layered over it (the preset's keys win)."""
    return merge_layers(data, preset)


def preset_overrides(preset: dict) -> list[str]:
    """The preset as ``--set`` strings (one per top-level section, JSON values), to go before
    the user's own overrides."""
    return [f"{k}={json.dumps(v)}" for k, v in preset.items()]
