"""Config files: ``.py`` (module-level variables) and ``.yaml``, with ``_base_`` inheritance.

* ``_base_ = 'path.py'`` or a list of paths, relative to the file; bases merge in order, then the
  child merges on top (child wins). Dicts merge recursively; any other value is replaced.
* ``dict(_delete_=True, ...)`` in a child replaces the base's dict instead of merging into it.
* ``cfg.merge_from_dotlist(['model.backbone.depth=34', 'train_pipeline.0.type=RandomFlip'])``
  overrides existing keys; values are parsed as Python literals (``1e-3``, ``[1, 2]``, ``None``),
  falling back to a plain string. A path that does not exist is an error naming the key.
* ``cfg.dump(path)`` writes the fully merged config as a loadable ``.py`` file.
"""
from __future__ import annotations

import ast
import copy
import difflib
import os
import pprint
import runpy
from typing import Any, Iterable, List, Optional


class ConfigError(Exception):
    """A config file or override is wrong; the message names the file and/or key."""


class ConfigDict(dict):
    """A dict whose keys are also attributes (``cfg.model.backbone.depth``)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        for k, v in list(self.items()):
            dict.__setitem__(self, k, _wrap(v))

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError:
            close = difflib.get_close_matches(key, list(self.keys()), n=3)
            hint = f" (did you mean {close}?)" if close else ""
            raise AttributeError(f"config has no key '{key}'{hint}") from None

    def __setattr__(self, key: str, value: Any) -> None:
        self[key] = value

    def __setitem__(self, key, value) -> None:
        super().__setitem__(key, _wrap(value))

    def __delattr__(self, key: str) -> None:
        del self[key]

    def __deepcopy__(self, memo):
        return ConfigDict({k: copy.deepcopy(v, memo) for k, v in self.items()})

    def to_dict(self) -> dict:
        return _unwrap(self)


def _wrap(v: Any) -> Any:
    if isinstance(v, dict) and not isinstance(v, ConfigDict):
        return ConfigDict(v)
    if isinstance(v, list):
        return [_wrap(x) for x in v]
    if isinstance(v, tuple):
        return tuple(_wrap(x) for x in v)
    return v


def _unwrap(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _unwrap(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_unwrap(x) for x in v]
    if isinstance(v, tuple):
        return tuple(_unwrap(x) for x in v)
    return v


def _merge(base: dict, child: dict) -> dict:
    """Merge ``child`` into a copy of ``base``: dicts recursively, ``_delete_`` replaces."""
    out = copy.deepcopy(base)
    for k, v in child.items():
        if isinstance(v, dict):
            v = dict(v)
            delete = v.pop("_delete_", False)
            if not delete and isinstance(out.get(k), dict):
                out[k] = _merge(out[k], v)
            else:
                out[k] = _strip_delete(v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _strip_delete(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _strip_delete(x) for k, x in v.items() if k != "_delete_"}
    if isinstance(v, list):
        return [_strip_delete(x) for x in v]
    return v


def _read_file(path: str) -> dict:
    if path.endswith(".py"):
        try:
            ns = runpy.run_path(path)
        except SyntaxError as err:
            raise ConfigError(f"{path}, line {err.lineno}: syntax error: {err.msg}") from err
        except Exception as err:  # NameError, ImportError, ... while running the file
            import traceback
            lines = [f.lineno for f in traceback.extract_tb(err.__traceback__)
                     if os.path.abspath(f.filename) == os.path.abspath(path)]
            where = f", line {lines[-1]}" if lines else ""
            raise ConfigError(f"{path}{where}: {type(err).__name__}: {err}") from err
        return {k: v for k, v in ns.items()
                if not k.startswith("__") and not callable(v) and not isinstance(v, type(os))}
    if path.endswith((".yaml", ".yml")):
        import yaml
        with open(path) as f:
            try:
                data = yaml.safe_load(f)
            except yaml.YAMLError as err:
                mark = getattr(err, "problem_mark", None)
                where = f", line {mark.line + 1}" if mark is not None else ""
                raise ConfigError(f"{path}{where}: invalid YAML: {err}") from err
        if data is None:
            return {}
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: a YAML config must be a mapping at top level")
        return data
    raise ConfigError(f"{path}: unsupported config type (use .py, .yaml or .yml)")


def _load(path: str, stack: tuple) -> dict:
    path = os.path.abspath(path)
    if path in stack:
        chain = " -> ".join(list(stack) + [path])
        raise ConfigError(f"_base_ cycle: {chain}")
    if not os.path.isfile(path):
        raise ConfigError(f"config file not found: {path}" +
                          (f" (named in _base_ of {stack[-1]})" if stack else ""))
    data = _read_file(path)
    bases = data.pop("_base_", [])
    if isinstance(bases, str):
        bases = [bases]
    merged: dict = {}
    for b in bases:
        bpath = os.path.join(os.path.dirname(path), b)
        if not os.path.isfile(bpath):
            raise ConfigError(f"{path}: _base_ file '{b}' not found (looked for {os.path.abspath(bpath)})")
        merged = _merge(merged, _load(bpath, stack + (path,)))
    return _merge(merged, data)


def parse_value(text: str) -> Any:
    """Parse an override value as a Python literal; a non-literal stays a string."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        if text in ("true", "True"):
            return True
        if text in ("false", "False"):
            return False
        if text in ("null", "none", "None"):
            return None
        return text


class Config(ConfigDict):
    """A merged config. Build with :meth:`fromfile` or from a dict."""

    filename: Optional[str] = None

    @classmethod
    def fromfile(cls, path: str) -> "Config":
        cfg = cls(_load(path, ()))
        dict.__setattr__(cfg, "filename", os.path.abspath(path))
        return cfg

    def merge_from_dotlist(self, overrides: Iterable[str], allow_new: bool = False) -> "Config":
        """Apply ``key.sub.0.name=value`` overrides in place; an unknown path is a ``ConfigError``."""
        for item in overrides:
            if "=" not in item:
                raise ConfigError(f"override '{item}' must look like key.path=value")
            key, text = item.split("=", 1)
            self.set_path(key.strip(), parse_value(text.strip()), allow_new=allow_new)
        return self

    def set_path(self, key: str, value: Any, allow_new: bool = False) -> None:
        parts = key.split(".")
        node: Any = self
        for i, p in enumerate(parts):
            last = i == len(parts) - 1
            where = ".".join(parts[: i + 1])
            if isinstance(node, (list, tuple)):
                if not p.lstrip("-").isdigit() or not -len(node) <= int(p) < len(node):
                    raise ConfigError(f"override '{key}': '{where}' is not a valid index into a list of {len(node)}")
                if last:
                    if isinstance(node, tuple):
                        raise ConfigError(f"override '{key}': '{'.'.join(parts[:i])}' is a tuple and cannot be changed")
                    node[int(p)] = _wrap(value)
                    return
                node = node[int(p)]
            elif isinstance(node, dict):
                if p not in node:
                    if last and allow_new:
                        node[p] = value
                        return
                    close = difflib.get_close_matches(p, [str(k) for k in node], n=3)
                    hint = f"; did you mean {close}?" if close else ""
                    src = f" in {self.filename}" if self.filename else ""
                    raise ConfigError(f"override '{key}': key '{where}' does not exist{src}{hint}")
                if last:
                    node[p] = value
                    return
                node = node[p]
            else:
                raise ConfigError(f"override '{key}': '{'.'.join(parts[:i])}' is a {type(node).__name__}, "
                                  f"not a dict or list")

    def dump(self, path: str) -> None:
        """Write the merged config as a ``.py`` file that :meth:`fromfile` loads back equal."""
        lines = ["# lidar3d config, fully merged (no _base_)\n"]
        for k, v in self.to_dict().items():
            lines.append(f"{k} = {pprint.pformat(v, width=100, sort_dicts=False)}\n")
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            f.writelines(lines)
        os.replace(tmp, path)

    def copy(self) -> "Config":
        out = Config(copy.deepcopy(self.to_dict()))
        dict.__setattr__(out, "filename", self.filename)
        return out


def check_keys(cfg: dict, allowed: List[str], where: str) -> None:
    """Raise ``ConfigError`` naming any key of ``cfg`` not in ``allowed`` (strict configs)."""
    unknown = [k for k in cfg if k not in allowed]
    if unknown:
        hints = {k: difflib.get_close_matches(k, allowed, n=2) for k in unknown}
        raise ConfigError(f"{where}: unknown key(s) {unknown}; closest: {hints}; allowed: {sorted(allowed)}")
