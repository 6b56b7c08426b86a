"""Config files: ``.py`` (module-level variables) and ``.yaml``, with ``_base_`` inheritance.

* ``_base_ = 'path.py'`` or a list of paths, relative to the file; bases merge in order, then the
  child merges on top (child wins). Dicts merge recursively; any other value is replaced. A child that
  assigns a variable its bases use runs them again with its value in that place (dicts merged), so
  the keys they derive from it follow.
* ``dict(_delete_=True, ...)`` in a child replaces the base's dict instead of merging into it; in a base, it
  also replaces that key of the bases listed before it.
* ``cfg.merge_from_dotlist(['model.backbone.depth=34', 'train_pipeline.0.type=RandomFlip'])``
  overrides keys; values are parsed as Python literals (``1e-3``, ``[1, 2]``, ``None``), falling back
  to a plain string. A path that does not exist is an error naming the key, except a new last key
  under a dict with a ``type`` (a registered part), which the part's constructor checks when it is
  built (``allow_new`` lifts the restriction for code that knows what it adds).
* **Linked variables.** An override of a top-level name that a ``.py`` file uses as a variable
  (``data_root``, ``train_pipeline``, ``val_dataloader`` in ``test_dataloader = val_dataloader``) is
  applied right after that file assigns it, and the files are run again, so every key derived from it
  follows (``data_root + '...'``, ``pipeline=train_pipeline``). An override under a derived key
  (``test_dataloader.batch_size``) changes that key only.
* **Strict top level.** :meth:`Config.check_top_level` (the runner calls it) refuses a top-level key
  that is neither one its consumer reads, nor a variable some file uses, nor ``_private``, naming the
  file, the line and the closest valid key.
* ``cfg.dump(path)`` writes the fully merged config as a loadable ``.py`` file.
"""
from __future__ import annotations

import ast
import builtins
import copy
import difflib
import os
import pprint
from typing import Any, Dict, Iterable, List, Optional, Set, Tuple

from .config_error import ConfigError
import yaml
import traceback
from .registry import constructor_params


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


def _merge(base: dict, child: dict, keep_delete: bool = False) -> dict:
    """Merge ``child`` into a copy of ``base``: dicts recursively, ``_delete_`` replaces.

    ``keep_delete``: a replacing dict keeps its ``_delete_`` mark, so that a file's result used as a base
    also replaces what the bases listed before it hold (the mark is consumed by that merge).
    """
    out = copy.deepcopy(base)
    for k, v in child.items():
        if isinstance(v, dict):
            v = dict(v)
            delete = v.pop("_delete_", False)
            if not delete and isinstance(out.get(k), dict):
                out[k] = _merge(out[k], v, keep_delete)
            else:
                out[k] = _strip_delete(v)
                if delete and keep_delete:
                    out[k]["_delete_"] = True
        else:
            out[k] = copy.deepcopy(v)
    return out


def _strip_delete(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _strip_delete(x) for k, x in v.items() if k != "_delete_"}
    if isinstance(v, list):
        return [_strip_delete(x) for x in v]
    return v


class _FileInfo:
    """What a ``.py`` config file assigns at top level (name -> line), which names it reads, and which
    names its imports bind (never config keys)."""

    def __init__(self, path: str, assigned: Dict[str, int], used: Set[str], imported: Set[str] = frozenset()):
        self.path, self.assigned, self.used, self.imported = path, assigned, used, set(imported)


def _targets(node: ast.AST) -> List[ast.Name]:
    if isinstance(node, ast.Name):
        return [node]
    if isinstance(node, (ast.Tuple, ast.List)):
        return [n for elt in node.elts for n in _targets(elt)]
    return []


def _analyse(tree: ast.Module, path: str) -> _FileInfo:
    assigned: Dict[str, int] = {}
    for stmt in tree.body:
        targets = stmt.targets if isinstance(stmt, ast.Assign) else \
            [stmt.target] if isinstance(stmt, (ast.AugAssign, ast.AnnAssign)) else []
        for t in targets:
            for name in _targets(t):
                assigned.setdefault(name.id, stmt.lineno)
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
    imported = {(a.asname or a.name).split(".")[0] for stmt in tree.body if isinstance(stmt, (ast.Import, ast.ImportFrom))
                for a in stmt.names}
    return _FileInfo(path, assigned, used, imported)


def _set_existing(node: Any, subpath: str, value: Any) -> Any:
    """``node`` with ``value`` at the dotted ``subpath`` if that path exists in it (else unchanged)."""
    if not subpath:
        return copy.deepcopy(value)
    parts = subpath.split(".")
    cur = node
    for i, p in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(cur, list) and p.lstrip("-").isdigit() and -len(cur) <= int(p) < len(cur):
            if last:
                cur[int(p)] = copy.deepcopy(value)
            cur = cur[int(p)]
        elif isinstance(cur, dict) and p in cur:
            if last:
                cur[p] = copy.deepcopy(value)
            cur = cur[p]
        else:
            return node
    return node


def _inject(tree: ast.Module, names: Iterable[str]) -> ast.Module:
    """After every top-level assignment of one of ``names`` insert ``name = __lidar3d_link__('name', name)``."""
    names = set(names)
    body = []
    for stmt in tree.body:
        body.append(stmt)
        targets = stmt.targets if isinstance(stmt, ast.Assign) else \
            [stmt.target] if isinstance(stmt, (ast.AugAssign, ast.AnnAssign)) else []
        hit = sorted({n.id for t in targets for n in _targets(t)} & names)
        for name in hit:
            call = ast.parse(f"{name} = __lidar3d_link__({name!r}, {name})").body[0]
            body.append(ast.copy_location(call, stmt))
    tree.body = body
    return ast.fix_missing_locations(tree)


def _read_file(path: str, links: Optional[Dict[str, List[Tuple[str, Any]]]] = None) -> Tuple[dict, Optional[_FileInfo]]:
    """The top-level variables of a config file and, for ``.py``, its :class:`_FileInfo`. ``links``:
    overrides ``{name: [(subpath, value), ...]}`` applied right after the file assigns ``name``."""
    if path.endswith(".py"):
        with open(path) as f:
            source = f.read()
        try:
            tree = ast.parse(source, filename=path)
        except SyntaxError as err:
            raise ConfigError(f"{path}, line {err.lineno}: syntax error: {err.msg}") from err
        info = _analyse(tree, path)

        def link(name, value):
            value = copy.deepcopy(value)   # `b = a` then `b.x=...`: only b changes
            for subpath, v in links.get(name, ()):
                value = _set_existing(value, subpath, v)
            return value

        if links:
            tree = _inject(tree, [n for n in links if n in info.assigned])
        ns = {"__file__": path, "__name__": "__lidar3d_config__", "__builtins__": builtins,
              "__lidar3d_link__": link}
        try:
            exec(compile(tree, path, "exec"), ns)
        except Exception as err:  # NameError, ImportError, ... while running the file
            lines = [f.lineno for f in traceback.extract_tb(err.__traceback__)
                     if os.path.abspath(f.filename) == os.path.abspath(path)]
            where = f", line {lines[-1]}" if lines else ""
            raise ConfigError(f"{path}{where}: {type(err).__name__}: {err}") from err
        return {k: v for k, v in ns.items() if not k.startswith("__") and not callable(v)
                and not isinstance(v, type(os)) and k not in info.imported}, info
    if path.endswith((".yaml", ".yml")):
        with open(path) as f:
            try:
                data = yaml.safe_load(f)
            except yaml.YAMLError as err:
                mark = getattr(err, "problem_mark", None)
                where = f", line {mark.line + 1}" if mark is not None else ""
                raise ConfigError(f"{path}{where}: invalid YAML: {err}") from err
        if data is None:
            return {}, None
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: a YAML config must be a mapping at top level")
        return data, None
    raise ConfigError(f"{path}: unsupported config type (use .py, .yaml or .yml)")


def _load(path: str, stack: tuple, links=None, infos: Optional[List[_FileInfo]] = None) -> dict:
    path = os.path.abspath(path)
    if path in stack:
        chain = " -> ".join(list(stack) + [path])
        raise ConfigError(f"_base_ cycle: {chain}")
    if not os.path.isfile(path):
        raise ConfigError(f"config file not found: {path}" +
                          (f" (named in _base_ of {stack[-1]})" if stack else ""))
    data, info = _read_file(path, links)
    if info is not None and infos is not None:
        infos.append(info)
    bases = data.pop("_base_", [])
    if isinstance(bases, str):
        bases = [bases]
    paths = []
    for b in bases:
        bpath = os.path.join(os.path.dirname(path), b)
        if not os.path.isfile(bpath):
            raise ConfigError(f"{path}: _base_ file '{b}' not found (looked for {os.path.abspath(bpath)})")
        paths.append(bpath)

    def load_bases(base_links, base_infos):
        merged: dict = {}
        for bpath in paths:
            merged = _merge(merged, _load(bpath, stack + (path,), base_links, base_infos))
        return merged

    base_infos: List[_FileInfo] = []
    merged = load_bases(links, base_infos)
    if info is not None:
        # a variable of a base that this file assigns again: the bases run again with this file's value
        # in its place, so the keys they derive from it follow (a child's point_cloud_range reaches the
        # base's pipelines)
        used = set().union(*(i.used for i in base_infos)) if base_infos else set()
        again = {}
        for n in info.assigned:
            if n in used and n in data:   # a dict merges into the base's value, as a config key would
                v = data[n]
                if isinstance(v, dict) and isinstance(merged.get(n), dict) and not v.get("_delete_", False):
                    v = _merge(merged[n], v)
                again[n] = [("", _strip_delete(v))]
        if again:
            base_infos = []
            merged = load_bases({**(links or {}), **again}, base_infos)
    if infos is not None:
        infos.extend(base_infos)
    return _merge(merged, data, keep_delete=True)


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
    _infos: Tuple[_FileInfo, ...] = ()       # the .py files of the _base_ chain
    _declared: frozenset = frozenset()        # variables a dumped config lists in _variables_

    @classmethod
    def fromfile(cls, path: str) -> "Config":
        infos: List[_FileInfo] = []
        data = _strip_delete(_load(path, (), None, infos))
        declared = data.pop("_variables_", None) or ()
        cfg = cls(data)
        dict.__setattr__(cfg, "filename", os.path.abspath(path))
        dict.__setattr__(cfg, "_infos", tuple(infos))
        dict.__setattr__(cfg, "_declared", frozenset(declared))
        dict.__setattr__(cfg, "_links", {})
        dict.__setattr__(cfg, "_history", [])
        return cfg

    def variables(self) -> Set[str]:
        """Top-level keys that some ``.py`` file of the chain reads as a variable (their values were
        copied into other keys when the file ran)."""
        used = set(self._declared)
        for info in self._infos:
            used |= info.used
        return {k for k in self if k in used}

    def merge_from_dotlist(self, overrides: Iterable[str], allow_new: bool = False) -> "Config":
        """Apply ``key.sub.0.name=value`` overrides in place (see the module docstring: linked variables,
        new keys); an unknown path is a ``ConfigError`` naming it."""
        parsed = []
        for item in overrides:
            if "=" not in item:
                raise ConfigError(f"override '{item}' must look like key.path=value")
            key, text = item.split("=", 1)
            parsed.append((key.strip(), parse_value(text.strip())))
        variables = self.variables()
        for key, _ in parsed:
            top = key.split(".")[0]
            if top.startswith("_") and top in self and top not in variables and self._infos:
                raise ConfigError(f"override '{key}': nothing in the config uses the private variable '{top}', "
                                  f"so the override would change nothing")
        linked = [(k, v) for k, v in parsed if k.split(".")[0] in variables]
        if linked and self._infos:
            links = {n: list(v) for n, v in self.__dict__.get("_links", {}).items()}
            for key, value in linked:
                top, _, sub = key.partition(".")
                links.setdefault(top, []).append((sub, value))
            data = _strip_delete(_load(self.filename, (), links))
            data.pop("_variables_", None)
            dict.clear(self)
            for k, v in data.items():
                self[k] = v
            dict.__setattr__(self, "_links", links)
            for key, value, new in self.__dict__.get("_history", []):   # earlier overrides, again
                self.set_path(key, value, allow_new=new)
        history = self.__dict__.setdefault("_history", [])
        for key, value in parsed:
            self.set_path(key, value, allow_new=allow_new)
            history.append((key, value, allow_new))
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
                    if last and (allow_new or "type" in node):
                        if not allow_new:
                            _check_new_argument(key, node["type"], p)
                        node[p] = value   # a registered part: its constructor checks it again when built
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

    def check_top_level(self, allowed: Iterable[str], consumer: str = "the runner") -> None:
        """Refuse a top-level key that ``consumer`` does not read, that no file uses as a variable and
        that is not ``_private``: a typo such as ``train_cgf`` would otherwise be ignored silently."""
        allowed = list(allowed)
        variables = self.variables()
        for k in self:
            if k in allowed or str(k).startswith("_") or k in variables:
                continue
            where = next(((i.path, i.assigned[k]) for i in reversed(self._infos) if k in i.assigned), None)
            loc = f"{where[0]}, line {where[1]}" if where else (self.filename or "config")
            close = difflib.get_close_matches(str(k), allowed, n=2)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            raise ConfigError(f"{loc}: unknown top-level key '{k}'{hint} ({consumer} reads {sorted(allowed)}; "
                              f"a plain variable must be used elsewhere in the config or start with '_')")

    def dump(self, path: str) -> None:
        """Write the merged config as a ``.py`` file that :meth:`fromfile` loads back equal."""
        lines = ["# lidar3d config, fully merged (no _base_)\n"]
        for k, v in self.to_dict().items():
            lines.append(f"{k} = {pprint.pformat(v, width=100, sort_dicts=False)}\n")
        variables = sorted(self.variables())
        if variables:
            lines.append(f"# plain variables of the original files (their uses are expanded above)\n"
                         f"_variables_ = {variables!r}\n")
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            f.writelines(lines)
        os.replace(tmp, path)

    def copy(self) -> "Config":
        out = Config(copy.deepcopy(self.to_dict()))
        for name in ("filename", "_infos", "_declared"):
            dict.__setattr__(out, name, getattr(self, name))
        dict.__setattr__(out, "_links", copy.deepcopy(self.__dict__.get("_links", {})))
        dict.__setattr__(out, "_history", list(self.__dict__.get("_history", [])))
        return out


def _check_new_argument(key: str, type_name: Any, name: str) -> None:
    """An override adds ``name`` to a ``type=type_name`` dict: refuse it now if that part cannot take it."""

    params = constructor_params(str(type_name))
    if params is not None and name not in params:
        close = difflib.get_close_matches(name, params, n=3)
        hint = f"; did you mean {close}?" if close else ""
        raise ConfigError(f"override '{key}': {type_name} takes no argument '{name}'{hint} (it accepts {params})")


def check_keys(cfg: dict, allowed: List[str], where: str) -> None:
    """Raise ``ConfigError`` naming any key of ``cfg`` not in ``allowed`` (strict configs)."""
    unknown = [k for k in cfg if k not in allowed]
    if unknown:
        hints = {k: difflib.get_close_matches(k, allowed, n=2) for k in unknown}
        raise ConfigError(f"{where}: unknown key(s) {unknown}; closest: {hints}; allowed: {sorted(allowed)}")
