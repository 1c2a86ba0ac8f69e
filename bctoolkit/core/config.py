"""Pydantic configuration: plugin sections selected by ``kind``, YAML loading with layered
overrides (model defaults -> YAML file -> ``--set a.b=c``), readable errors.

Every plugin section is a :class:`PluginConfig`; its ``kind`` is looked up in the plugin
registry and the section is validated against that plugin's own ``Config`` model, so
third-party plugins extend the schema without touching this file.

``--set`` values are parsed as YAML, so lists and mappings work::

    --set estimator.num_particles=500 --set 'scenario.hole_pose=[0.55, 0.01, 0.3]'
    --set 'scenario.geometry={kind: polygon, outline: [[0,0],[0.02,0],[0,0.02]]}'

Setting a section's ``kind`` to another plugin drops the previous plugin's fields of that
section (they would not validate against the new plugin); ``kind`` overrides apply first.
"""

from __future__ import annotations

import copy
import functools
import math
import types
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, Union, get_args, get_origin

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from bctoolkit.core import registry
from bctoolkit.core.errors import ConfigError, UnknownPluginError

__all__ = [
    "StrictModel", "PluginConfig", "Plugin", "PluginSection", "build", "merge_layers",
    "plugin_class", "load_yaml",
    "parse_overrides", "apply_overrides", "load_config", "validate", "dump_yaml", "write_resolved",
    "format_validation_error", "PositiveFloat", "NonNegativeFloat",
    "BoundsConfig", "CameraConfig", "ProbeConfig", "ScenarioConfig", "VisionConfig",
    "BudgetConfig", "InsertionConfig", "StopRuleConfig", "EpisodeConfig",
]

M = TypeVar("M", bound=BaseModel)

#: config field types for standard deviations and rates: finite and > 0, or finite and >= 0
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]


def _leaf_types(tp) -> set:
    """The value types a field annotation admits, through Annotated, unions and containers."""
    origin = get_origin(tp)
    if origin is Annotated:
        return _leaf_types(get_args(tp)[0])
    if origin is Literal:
        return {type(a) for a in get_args(tp)}
    if origin in (Union, types.UnionType, list, tuple, set, frozenset):
        return set().union(*(_leaf_types(a) for a in get_args(tp) if a is not Ellipsis))
    return {tp}


@functools.cache
def _numeric_not_bool(model: type, name: str) -> bool:
    """Whether field ``name`` of ``model`` holds numbers (int/float) and never a bool."""
    leaves = _leaf_types(model.model_fields[name].annotation)
    return bool(leaves & {int, float}) and bool not in leaves


def _has_bool(value) -> bool:
    if isinstance(value, (list, tuple)):
        return any(_has_bool(x) for x in value)
    return isinstance(value, (bool, np.bool_))


class StrictModel(BaseModel):
    """Base for config sections: unknown keys are errors (a typo must not be ignored); numeric
    fields refuse booleans (YAML ``true`` is not 1) and NaN/±inf (a field where infinity means
    something opts in with ``Field(allow_inf_nan=True)`` and documents it)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, validate_default=True,
                              allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_numbers(cls, value, info: ValidationInfo):
        if info.field_name and _has_bool(value) and _numeric_not_bool(cls, info.field_name):
            raise ValueError("expected a number, got a boolean (YAML reads "
                             "true/false/yes/no/on/off as booleans): write the number")
        return value


class PluginConfig(StrictModel):
    """Base of every plugin's config; ``kind`` names the registered plugin."""

    kind: str


def plugin_class(kind: str, name: str):
    return registry.get(kind, name)


def _config_model(kind: str, name: str) -> type[PluginConfig]:
    cls = registry.get(kind, name)
    return getattr(cls, "Config", PluginConfig)


def _plugin_validator(kind: str):
    def validate_plugin(value: Any):
        if isinstance(value, str):
            value = {"kind": value}
        if isinstance(value, PluginConfig):
            value = value.model_dump()
        if not isinstance(value, dict):
            raise ValueError(
                f"expected a mapping with a 'kind' key naming a {kind} plugin, got {value!r}")
        if "kind" not in value:
            raise ValueError(
                f"missing 'kind'; valid {kind} names: {', '.join(registry.names(kind))}"
            )
        model = _config_model(kind, str(value["kind"]))
        return model.model_validate(value)

    return validate_plugin


def Plugin(kind: str):  # noqa: N802 - reads like a type
    """Annotated type of a plugin section of the given registry kind."""
    return Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_plugin_validator(kind))]


def _section_validator(kind: str):
    def validate_section(value: Any) -> dict:
        if isinstance(value, str):
            value = {"kind": value}
        if isinstance(value, PluginConfig):
            value = value.model_dump(mode="json")
        if not isinstance(value, dict) or "kind" not in value:
            raise ValueError(f"expected a {kind} plugin section with a 'kind' key, e.g. "
                             f"{{kind: {(registry.names(kind) or ['NAME'])[0]}}}")
        model = _config_model(kind, str(value["kind"]))  # unknown kind: the closest names
        try:
            model.model_validate(value)
        except ValidationError as e:
            errs = "; ".join(_error_lines(e, with_input=False))
            raise ValueError(f"invalid {value['kind']!r} {kind} section: {errs}") from None
        return copy.deepcopy(value)

    return validate_section


def PluginSection(kind: str):  # noqa: N802 - reads like a type
    """A nested plugin section kept as the mapping it was written as (so it dumps unchanged
    and is built later with :func:`build`), validated against the plugin's ``Config`` with
    its parent: an unknown ``kind``, key or value fails when the parent config is validated."""
    return Annotated[dict[str, Any], BeforeValidator(_section_validator(kind))]


def build(kind: str, cfg: PluginConfig | dict | str, *args, **kwargs):
    """Instantiate the plugin named by ``cfg.kind``: ``cls(validated_cfg, *args, **kwargs)``."""
    try:
        cfg = _plugin_validator(kind)(cfg)
    except ValidationError as e:
        msg = format_validation_error(e).replace("invalid configuration",
                                                 f"invalid {kind} configuration")
        raise ConfigError(msg) from None
    except ValueError as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(f"invalid {kind} configuration: {e}") from None
    cls = registry.get(kind, cfg.kind)
    return cls(cfg, *args, **kwargs)


# ----------------------------------------------------------------------------- loading
def load_yaml(path: str | Path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"{p}: invalid YAML{where}: {getattr(e, 'problem', e)}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"{p}: the top level must be a mapping of sections, got {type(data).__name__}")
    return data


def parse_overrides(items: list[str] | tuple[str, ...] | None) -> list[tuple[list[str], Any]]:
    """Parse ``a.b=c`` strings; the value is YAML (``[1, 2]``, ``{k: v}``, ``null``, ``1e-3``)."""
    out = []
    for item in items or ():
        if "=" not in item:
            raise ConfigError(
                f"--set {item!r}: expected KEY=VALUE, e.g. --set estimator.num_particles=500")
        key, raw = item.split("=", 1)
        key = key.strip()
        if not key or any(not part for part in key.split(".")):
            raise ConfigError(f"--set {item!r}: empty key segment in {key!r}")
        try:
            value = yaml.safe_load(raw) if raw.strip() else ""
            if isinstance(value, str):  # PyYAML (YAML 1.1) reads 1e-3 as a string
                try:
                    if value.strip().lower() not in ("nan", "inf", "-inf", "+inf"):
                        value = float(value)
                except ValueError:
                    pass
        except yaml.YAMLError as e:
            problem = getattr(e, "problem", e)
            raise ConfigError(
                f"--set {key}: value {raw!r} is not valid YAML ({problem})") from None
        out.append((key.split("."), value))
    return out


def merge_layers(base: Any, over: Any) -> Any:
    """Deep-merge config layer ``over`` onto ``base`` (the rule of defaults -> file -> --set):
    mappings merge key by key, anything else is replaced; a mapping whose ``kind`` names
    another plugin replaces the section whole (the old plugin's fields do not apply)."""
    if isinstance(base, dict) and isinstance(over, dict):
        if "kind" in over and base.get("kind") not in (None, over["kind"]):
            return copy.deepcopy(over)  # another plugin: the old plugin's fields do not apply
        out = dict(base)
        for k, v in over.items():
            out[k] = merge_layers(base.get(k), v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(over)


def apply_overrides(data: dict, overrides: list[tuple[list[str], Any]]) -> dict:
    """Apply parsed overrides to a nested dict (``kind`` keys first)."""
    data = copy.deepcopy(data)
    ordered = sorted(overrides, key=lambda kv: 0 if kv[0][-1] == "kind" else 1)
    for path, value in ordered:
        node = data
        for i, part in enumerate(path[:-1]):
            nxt = node.get(part)
            if nxt is None:
                nxt = node[part] = {}
            elif not isinstance(nxt, dict):
                raise ConfigError(
                    f"--set {'.'.join(path)}: {'.'.join(path[: i + 1])} is {nxt!r}, not a section"
                )
            node = nxt
        last = path[-1]
        if last == "kind" and isinstance(node.get("kind"), str) and node["kind"] != value:
            node.clear()
        node[last] = merge_layers(node.get(last), value) if last in node else value
    return data


def _error_lines(err: ValidationError, with_input: bool = True) -> list[str]:
    """``loc: message (got value)`` per error of ``err``."""
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]
                       if not (isinstance(p, str) and p.startswith("function-")))
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        if e["type"] == "extra_forbidden":
            msg = "unknown key (check the spelling; see the plugin's config with `bctoolkit list`)"
        if e["type"] == "finite_number":
            msg = "must be a finite number (NaN and ±inf are not allowed here)"
        shown = with_input and e["type"] != "missing"
        got = f" (got {_short(e.get('input'))})" if shown else ""
        lines.append(f"{loc or '<top>'}: {msg}{got}")
    return lines


def format_validation_error(err: ValidationError, data: dict | None = None) -> str:
    lines = _error_lines(err)
    return "invalid configuration:\n" + "\n".join("  " + line for line in lines)


def _short(v: Any, n: int = 80) -> str:
    s = repr(v)
    return s if len(s) <= n else s[: n - 3] + "..."


def validate(model: type[M], data: dict) -> M:
    """Validate ``data`` against ``model``; raise :class:`ConfigError` with a readable message."""
    try:
        return model.model_validate(data)
    except ValidationError as e:
        raise ConfigError(format_validation_error(e, data)) from None
    except UnknownPluginError:
        raise


def load_config(model: type[M], path: str | Path | None = None,
                overrides: list[str] | None = None, base: dict | None = None) -> M:
    """defaults (the model's) -> ``base`` dict -> YAML file -> ``--set`` overrides."""
    try:  # the model's own defaults, so that ``--set section.key=v`` merges into them
        data: dict = model().model_dump(mode="json")
    except (ValidationError, ConfigError, registry.PluginLoadError):
        data = {}
    if base:
        data = merge_layers(data, base)
    if path is not None:
        data = merge_layers(data, load_yaml(path))
    data = apply_overrides(data, parse_overrides(overrides))
    return validate(model, data)


def _to_builtin(obj):
    if isinstance(obj, dict):
        return {k: _to_builtin(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_builtin(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _to_builtin(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dump_yaml(cfg: BaseModel | dict) -> str:
    data = cfg.model_dump(mode="json") if isinstance(cfg, BaseModel) else cfg
    return yaml.safe_dump(_to_builtin(data), sort_keys=False)


def write_resolved(cfg: BaseModel | dict, directory: str | Path,
                   name: str = "resolved_config.yaml") -> Path:
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    p = d / name
    p.write_text(dump_yaml(cfg))
    return p


# ----------------------------------------------------------------------------- episode schema
def _finite3(v):
    if v is None:
        return v
    a = [float(x) for x in v]
    if len(a) != 3 or not all(math.isfinite(x) for x in a):
        raise ValueError("expected 3 finite numbers [x (m), y (m), theta (rad)]")
    return a


class BoundsConfig(StrictModel):
    """Support of the uniform prior: centre (x, y, θ) ± (half_xy, half_xy, half_theta)."""

    center: list[float] = Field(default_factory=lambda: [0.55, 0.0, 0.0])
    half_xy: float = Field(0.015, gt=0, description="m")
    half_theta: float = Field(math.pi, gt=0, le=math.pi, description="rad; π = full circle")

    _c = field_validator("center")(classmethod(lambda cls, v: _finite3(v)))

    def to_bounds(self):
        from bctoolkit.core.actions import PoseBounds

        return PoseBounds.around(self.center, self.half_xy, self.half_theta)


class CameraConfig(StrictModel):
    """Wrist depth camera as the estimator knows it (nominal intrinsics and hand-eye mount).

    The camera sits at ``p_TC`` in the tool frame T (origin at the peg tip, z up the peg) and
    looks at the tool-frame point ``look_at_T`` (default: the point under the tip where the
    block top is during the vision phase), camera x-axis along the tool x-axis.
    """

    width: int = Field(64, gt=0)
    height: int = Field(64, gt=0)
    fov_y: float = Field(0.6, gt=0, lt=math.pi, description="vertical field of view, rad")
    p_TC: list[float] = Field(default_factory=lambda: [0.0, -0.06, 0.08])
    look_at_T: list[float] = Field(default_factory=lambda: [0.0, 0.0, -0.12])
    observe_height: float = Field(
        0.12, gt=0, description="tool-tip height above the block top during the vision phase, m")

    _p = field_validator("p_TC", "look_at_T")(classmethod(lambda cls, v: _finite3(v)))

    def intrinsics(self):
        from bctoolkit.core.observations import CameraIntrinsics

        return CameraIntrinsics.from_fov(self.width, self.height, self.fov_y)


class ProbeConfig(StrictModel):
    """Guarded probe as the estimator knows it (the world may differ)."""

    reference: list[float] | None = Field(None, description="X_WR planar; default: bounds centre")
    approach_height: float = Field(0.01, gt=0,
                                   description="m above the block top where the dip starts")
    max_displacement: float = Field(0.02, gt=0, description="m of descent before stopping")
    force_threshold: float = Field(5.0, gt=0, description="N, |f| stop threshold")
    speed: float = Field(0.02, gt=0, description="m/s descent speed (free space)")
    contact_speed: float | None = Field(
        0.005, gt=0, description="m/s descent speed within contact_band of every nominal landing "
        "height (block top and rim chamfer, pocket floor, table) so that a guarded stop is "
        "quasi-static: an impact at v gives |f| ≈ v·√(k·m) (k contact stiffness, m the arm's "
        "apparent mass), which should not exceed force_threshold; null: speed throughout")
    contact_band: float = Field(0.002, gt=0, description="m above each landing height where "
                                "contact_speed applies (room for the arm to slow down)")
    contact_band_below: float = Field(
        0.0005, ge=0, description="m below each landing height (below the rim chamfer for the top "
                                  "face) where contact_speed still applies")

    _r = field_validator("reference")(classmethod(lambda cls, v: _finite3(v)))


class ScenarioConfig(StrictModel):
    """The task: geometry, ground-truth hole pose (or null: sampled in the bounds from the
    seed), prior bounds, camera and probe settings; ``world`` picks the robot adapter."""

    geometry: Plugin("geometry") = Field(default_factory=lambda: {"kind": "rectangle_teeth"})
    hole_pose: list[float] | None = None
    bounds: BoundsConfig = Field(default_factory=BoundsConfig)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    probe: ProbeConfig = Field(default_factory=ProbeConfig)
    world: Plugin("adapter") = Field(default_factory=lambda: {"kind": "drake_iiwa"})

    _h = field_validator("hole_pose")(classmethod(lambda cls, v: _finite3(v)))

    @model_validator(mode="after")
    def _hole_pose_in_bounds(self):
        """``hole_pose`` (m, m, rad) must lie in ``bounds`` (θ wrapped; 1 µm / 1 µrad slack)."""
        if self.hole_pose is None:
            return self
        b, (x, y, th) = self.bounds, self.hole_pose
        cx, cy, cth = b.center
        dth = abs((th - cth + math.pi) % (2 * math.pi) - math.pi)
        if max(abs(x - cx), abs(y - cy)) > b.half_xy + 1e-6 or dth > b.half_theta + 1e-6:
            raise ValueError(
                f"scenario.hole_pose {[x, y, th]} lies outside scenario.bounds (center {b.center}"
                f" ± {b.half_xy} m in x and y, ± {b.half_theta:.4g} rad in θ); put hole_pose "
                f"inside the bounds, or move/widen scenario.bounds (center, half_xy, half_theta) "
                f"to contain it, or set hole_pose: null to sample it in the bounds")
        return self


class VisionConfig(StrictModel):
    frames: int = Field(3, ge=0, description="γ: depth frames in the vision phase")


class BudgetConfig(StrictModel):
    probes: int = Field(10, ge=0, description="maximum number of contact probes")


class InsertionConfig(StrictModel):
    """The insertion after the contact phase: at the estimate, then, after a failure (jam,
    force limit, outside the pocket), retries up to ``max_attempts`` in all. A bare boolean
    (``insert: true | false``) is ``enabled``."""

    enabled: bool = Field(True, description="insert at the end of the episode")
    max_attempts: int = Field(3, ge=1, le=50, description="insertions at most, the first "
                              "included (1: no retry)")
    recovery: Literal["belief", "spiral", "none"] = Field(
        "belief", description="after a failed insertion: 'belief' updates the estimator on the "
        "failure and retries where its belief predicts the highest success (estimators without "
        "that update use 'spiral'); 'spiral' retries on an Archimedean spiral around the first "
        "pose; 'none' stops after the first attempt")
    spiral_pitch: float | None = Field(
        None, gt=0, le=0.01, description="m between the spiral's turns and between its "
        "successive points; null: the geometry's clearance")

    @model_validator(mode="before")
    @classmethod
    def _from_bool(cls, data):
        """``insert: true | false`` -> ``{enabled: ...}`` (the older flag)."""
        return {"enabled": data} if isinstance(data, bool) else data


class StopRuleConfig(StrictModel):
    """When the contact phase ends before ``budget.probes`` (the hard cap). ``mode``: the
    heaviest yaw mode (modulo the part's symmetry) holds at least ``mode_mass`` of the belief
    and its position and yaw spreads are below the thresholds; ``policy``: the policy's (else
    the estimator's) own stopping test; ``none``: the budget alone."""

    rule: Literal["mode", "policy", "none"] = Field(
        "policy", description="mode: the mode-aware stop; policy: the policy's own test "
        "(policy.stop); none: probe until budget.probes")
    mode_mass: float = Field(0.99, gt=0, le=1, description="mass the heaviest mode must hold")
    position_spread: float | None = Field(
        None, gt=0, description="weighted RMS position spread of the heaviest mode below which "
        "it may stop, m; null: the geometry's clearance")
    yaw_spread: float | None = Field(
        None, gt=0, description="RMS yaw spread of the heaviest mode below which it may stop, "
        "rad; null: the yaw that moves the peg's farthest rim point by the clearance")


class EpisodeConfig(StrictModel):
    """One episode: scenario + estimator + policy + budgets."""

    seed: int = Field(0, ge=0, description="episode seed (world, estimator, policy streams)")
    scenario: ScenarioConfig = Field(default_factory=ScenarioConfig)
    estimator: Plugin("estimator") = Field(default_factory=lambda: {"kind": "smc"})
    policy: Plugin("policy") = Field(default_factory=lambda: {"kind": "info_gain"})
    vision: VisionConfig = Field(default_factory=VisionConfig)
    budget: BudgetConfig = Field(default_factory=BudgetConfig)
    stop: StopRuleConfig = Field(default_factory=StopRuleConfig)
    insert: InsertionConfig = Field(default_factory=InsertionConfig)
    name: str = "episode"

    model_config = ConfigDict(extra="forbid", validate_assignment=True, validate_default=True)
