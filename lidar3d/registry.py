"""Registries: one name -> class (or function) table per kind of part, and `build(cfg, registry)`.

A part registers with a decorator::

    @BACKBONES.register()
    class MinkUNet(nn.Module): ...

and is built from a config dict whose ``type`` names it::

    build(dict(type='MinkUNet', depth=34), BACKBONES)

Every registered module is imported by its package ``__init__`` (and ``lidar3d/__init__`` imports
the packages lazily through :func:`import_all_parts`), so a registry is never missing a part because
some module was not imported.
"""
from __future__ import annotations

import copy
import difflib
import importlib
import inspect
from typing import Any, Callable, Dict, Optional
from .config_types import check_arguments


class Registry:
    """A named table of buildable parts."""

    def __init__(self, name: str):
        self.name = name
        self._parts: Dict[str, Any] = {}

    def __repr__(self) -> str:
        return f"Registry({self.name!r}, {sorted(self._parts)})"

    def __contains__(self, key: str) -> bool:
        import_all_parts()
        return key in self._parts

    def __len__(self) -> int:
        return len(self._parts)

    def keys(self):
        import_all_parts()
        return sorted(self._parts)

    def register(self, name: Optional[str] = None, force: bool = False, obj: Any = None) -> Callable:
        """Register ``obj`` (or, as a decorator, the decorated class/function) under ``name``.

        A second registration of the same name raises ``KeyError`` unless ``force=True``.
        """

        def _register(target):
            key = name or target.__name__
            if key in self._parts and not force and self._parts[key] is not target:
                raise KeyError(f"'{key}' is already registered in registry '{self.name}' "
                               f"(by {self._parts[key].__module__}); pass force=True to replace it")
            self._parts[key] = target
            return target

        if obj is not None:
            return _register(obj)
        return _register

    def get(self, key: str) -> Any:
        """The part registered as ``key``; ``KeyError`` naming the registry and close names if absent."""
        if key not in self._parts:
            import_all_parts()
        if key not in self._parts:
            close = difflib.get_close_matches(key, list(self._parts), n=3, cutoff=0.4)
            hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
            raise KeyError(f"'{key}' is not registered in registry '{self.name}'{hint} "
                           f"(registered: {', '.join(sorted(self._parts)) or 'none'})")
        return self._parts[key]


MODELS = Registry("models")
BACKBONES = Registry("backbones")
NECKS = Registry("necks")
HEADS = Registry("heads")
ATTENTION = Registry("attention")
DATASETS = Registry("datasets")
TRANSFORMS = Registry("transforms")
METRICS = Registry("metrics")
OPTIMIZERS = Registry("optimizers")
SCHEDULERS = Registry("schedulers")
HOOKS = Registry("hooks")
LOSSES = Registry("losses")
_REGISTRIES = (MODELS, BACKBONES, NECKS, HEADS, ATTENTION, DATASETS, TRANSFORMS, METRICS, OPTIMIZERS, SCHEDULERS,
               HOOKS, LOSSES)

# Packages whose __init__ imports every module that registers a part.
_PART_PACKAGES = (
    "lidar3d.engine",
    "lidar3d.attention",
    "lidar3d.models",
    "lidar3d.datasets",
    "lidar3d.evaluation",
    "lidar3d.selfsup",
)
_imported = False


def import_all_parts() -> None:
    """Import every package that registers parts (once). Missing packages are skipped."""
    global _imported
    if _imported:
        return
    _imported = True
    for pkg in _PART_PACKAGES:
        try:
            importlib.import_module(pkg)
        except ModuleNotFoundError as err:
            if err.name != pkg:  # a real missing dependency inside the package: surface it
                raise


def constructor_params(type_name: str) -> Optional[list]:
    """The keyword arguments that the part registered as ``type_name`` accepts, or None when it takes
    ``**kwargs``, is not registered, or several registries hold that name (then the build checks)."""
    import_all_parts()
    parts = {id(p): p for r in _REGISTRIES for p in [r._parts.get(type_name)] if p is not None}
    if len(parts) != 1:
        return None
    part = next(iter(parts.values()))
    try:
        params = inspect.signature(part).parameters
    except (TypeError, ValueError):
        return None
    if any(p.kind == p.VAR_KEYWORD for p in params.values()):
        return None
    return [name for name in params if name != "self"]


def build(cfg: Optional[dict], registry: Registry, **default_args) -> Any:
    """Build the part ``cfg['type']`` from ``registry`` with the other keys as keyword arguments.

    ``default_args`` fill keys that ``cfg`` does not set (e.g. ``in_channels`` inferred by the caller).
    Nested dicts are passed as they are: a part that holds sub-parts builds them itself (with the
    registry it knows), which is what lets it pass inferred channels forward. ``None`` builds ``None``.
    """
    if cfg is None:
        return None
    if not isinstance(cfg, dict) or "type" not in cfg:
        raise TypeError(f"a config for registry '{registry.name}' must be a dict with a 'type' key, got {cfg!r}")
    args = copy.deepcopy(dict(cfg))
    part = registry.get(args.pop("type"))
    check_arguments(part, args, f"{registry.name}.{cfg['type']}")
    for k, v in default_args.items():
        args.setdefault(k, v)
    try:
        return part(**args)
    except TypeError as err:
        # Name the offending key when the constructor rejects it (strict configs: unknown key = error).
        if inspect.isclass(part) or inspect.isfunction(part):
            try:
                sig = inspect.signature(part)
                params = sig.parameters
                if not any(p.kind == p.VAR_KEYWORD for p in params.values()):
                    unknown = [k for k in args if k not in params]
                    if unknown:
                        accepted = [p for p in params if p != 'self']
                        close = {k: difflib.get_close_matches(k, accepted, n=2) for k in unknown}
                        hint = "; ".join(f"did you mean {c} for '{k}'?" for k, c in close.items() if c)
                        raise TypeError(f"{registry.name}.{cfg['type']}: unknown config key(s) {unknown}"
                                        f"{'; ' + hint if hint else ''}; accepted: {accepted}") from err
            except ValueError:
                pass
        raise TypeError(f"building {registry.name}.{cfg['type']} failed: {err}") from err
