"""Plugin registries, one per kind, filled by ``@register(kind, name)``.

Built-in plugins live in the modules listed in ``BUILTIN_MODULES`` and are imported lazily on
first lookup (plugin modules keep heavy imports such as pydrake inside functions, so listing
plugins is cheap). Third-party plugins are discovered through the entry-point group
``bctoolkit.plugins``: each entry point names a module (``pkg.module``) whose import runs its
``@register`` decorators, or an object (``pkg.module:attr``) that is a callable taking no
arguments (called once) or an already-registered class.

A registered class may carry a ``Config`` attribute: a subclass of
:class:`bctoolkit.core.config.PluginConfig` whose ``kind`` selects the class in YAML.
"""

from __future__ import annotations

import difflib
import importlib
import importlib.util
import warnings
from dataclasses import dataclass
from importlib import metadata

from bctoolkit.core.errors import BctoolkitError, UnknownPluginError

__all__ = ["KINDS", "register", "get", "get_entry", "names", "entries", "load_plugins",
           "ENTRY_POINT_GROUP", "PluginLoadError"]

ENTRY_POINT_GROUP = "bctoolkit.plugins"

KINDS = ("estimator", "likelihood", "renderer", "contact_model", "policy", "geometry",
         "adapter", "executor")

BUILTIN_MODULES: dict[str, tuple[str, ...]] = {
    "geometry": ("bctoolkit.geometry.profiles",),
    "renderer": ("bctoolkit.sim.render.batched", "bctoolkit.sim.render.vtk",
                 "bctoolkit.sim.render.profile"),
    "contact_model": ("bctoolkit.sim.contact.quasistatic", "bctoolkit.sim.contact.drake_model"),
    "likelihood": ("bctoolkit.likelihoods.depth", "bctoolkit.likelihoods.contact",
                   "bctoolkit.likelihoods.trajectory", "bctoolkit.likelihoods.joint",
                   "bctoolkit.likelihoods.insertion"),
    "estimator": ("bctoolkit.estimators.smc", "bctoolkit.estimators.ukf",
                  "bctoolkit.estimators.factor_graph", "bctoolkit.estimators.icp",
                  "bctoolkit.estimators.foundationpose"),
    "policy": ("bctoolkit.policies.map", "bctoolkit.policies.thompson",
               "bctoolkit.policies.info_gain", "bctoolkit.policies.random",
               "bctoolkit.policies.recorded"),
    "adapter": ("bctoolkit.sim.adapter", "bctoolkit.sim.replay", "bctoolkit.sim.rosbag"),
    "executor": ("bctoolkit.experiments.executors",),
}


class PluginLoadError(BctoolkitError, ImportError):
    """A plugin module exists but failed to import."""


@dataclass(frozen=True)
class Entry:
    kind: str
    name: str
    obj: object
    description: str
    source: str  # "builtin" or the distribution name of an entry point


_REGISTRY: dict[str, dict[str, Entry]] = {k: {} for k in KINDS}
_loaded_builtin: set[str] = set()
_entry_points_loaded = False
_current_source = "builtin"


def _check_kind(kind: str) -> None:
    if kind not in _REGISTRY:
        close = difflib.get_close_matches(kind, KINDS, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise UnknownPluginError(
            f"unknown plugin kind {kind!r}; valid kinds: {', '.join(KINDS)}.{hint}")


def register(kind: str, name: str, description: str | None = None):
    """Class/function decorator registering ``obj`` as plugin ``name`` of ``kind``.

    The one-line description defaults to the first line of the docstring. Registering the
    same name twice with a different object is an error (a silent override would make a
    config mean two things).
    """
    _check_kind(kind)

    def deco(obj):
        desc = description
        if desc is None:
            doc = (obj.__doc__ or "").strip()
            desc = doc.splitlines()[0].strip() if doc else ""
        prev = _REGISTRY[kind].get(name)
        if prev is not None and prev.obj is not obj and _qualname(prev.obj) != _qualname(obj):
            raise BctoolkitError(
                f"plugin {kind}/{name} is already registered by {_qualname(prev.obj)}; "
                f"pick another name for {_qualname(obj)}"
            )
        _REGISTRY[kind][name] = Entry(kind, name, obj, desc, _current_source)
        try:
            obj.plugin_name = name
            obj.plugin_kind = kind
        except (AttributeError, TypeError):
            pass
        return obj

    return deco


def _qualname(obj) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"


def _load_builtin(kind: str) -> None:
    if kind in _loaded_builtin:
        return
    _loaded_builtin.add(kind)
    for mod in BUILTIN_MODULES.get(kind, ()):
        try:
            spec = importlib.util.find_spec(mod)
        except ModuleNotFoundError:
            spec = None
        if spec is None:
            continue  # not part of this build
        try:
            importlib.import_module(mod)
        except Exception as e:
            _loaded_builtin.discard(kind)
            raise PluginLoadError(f"built-in plugin module {mod} failed to import: {e!r}") from e


def preload_builtin() -> None:
    """Import every built-in plugin module now: a sweep worker calls this before its first
    episode, so that an import's time never counts against an episode's timeout. A module
    that fails here fails again, with its error, when an episode needs it."""
    for kind in BUILTIN_MODULES:
        try:
            _load_builtin(kind)
        except PluginLoadError:
            pass


def load_plugins(force: bool = False) -> None:
    """Discover third-party plugins from the ``bctoolkit.plugins`` entry-point group."""
    global _entry_points_loaded, _current_source
    if _entry_points_loaded and not force:
        return
    _entry_points_loaded = True
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(getattr(ep, "dist", None), "name", None) or ep.value
        _current_source = dist
        try:
            obj = ep.load()
            if callable(obj) and not isinstance(obj, type) and not hasattr(obj, "plugin_name"):
                obj()
        except Exception as e:  # a broken third-party plugin must not take the toolkit down
            warnings.warn(f"bctoolkit plugin entry point {ep.name!r} ({ep.value}) failed to "
                          f"load: {e!r}", stacklevel=2)
        finally:
            _current_source = "builtin"


def _ensure(kind: str) -> None:
    _check_kind(kind)
    _load_builtin(kind)
    load_plugins()


def get_entry(kind: str, name: str) -> Entry:
    _ensure(kind)
    table = _REGISTRY[kind]
    if name not in table:
        valid = sorted(table)
        close = difflib.get_close_matches(str(name), valid, n=1, cutoff=0.5)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise UnknownPluginError(
            f"unknown {kind} {name!r}; valid {kind} names: "
            f"{', '.join(valid) or '(none registered)'}.{hint}"
        )
    return table[name]


def get(kind: str, name: str):
    """The object registered as ``name`` for ``kind``; unknown names raise
    :class:`UnknownPluginError` listing the valid names and the closest match."""
    return get_entry(kind, name).obj


def names(kind: str) -> list[str]:
    _ensure(kind)
    return sorted(_REGISTRY[kind])


def entries(kind: str | None = None) -> list[Entry]:
    kinds = KINDS if kind is None else (kind,)
    out = []
    for k in kinds:
        _ensure(k)
        out.extend(_REGISTRY[k][n] for n in sorted(_REGISTRY[k]))
    return out


def _unregister(kind: str, name: str) -> None:
    """Test helper."""
    _REGISTRY[kind].pop(name, None)
