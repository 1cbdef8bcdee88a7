"""One compiled loop per compensator: generated from the template, cached on disk.

numba compiles a function once per argument *type*; a compensator's update passed as an
argument would be a new type in every process and defeat numba's on-disk cache. So the
compensator's stage is bound as a *global* of a copy of the template
:mod:`.loop_template` instead (the numba issues behind it are cited there): this module
writes that copy to the kernel cache directory under a name that hashes every source the
compiled loop depends on, imports it, binds ``compensator_init`` / ``compensator_update``
and returns its ``kernel``.

The sources are derived, not listed (:func:`dependencies`): from the template's
``kernel`` and the compensator's two functions, every function they reach through their
globals, transitively, within the package; each one's file, and the file a constant it
reads was imported from. numba resolves a jitted function's globals the same way (a
global is a compile-time constant), so these files are the ones that can change the
compiled loop. An ``@overload`` is assumed to live in the module of the function it
implements (as in :mod:`dualaxis.elements.controllers`): that file is then hashed too. numba then caches the compiled loop next to the copy, so a later process
only loads it (~0.2 s), and any change of a source gives a new name, never a stale
cache.

The cache directory is ``$DUALAXIS_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/dualaxis/kernels`` (``~/.cache/dualaxis/kernels``), else a folder in
the system's temporary directory.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
import threading
import types
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numba

from dualaxis.compensators import CompiledStage
from dualaxis.simulation.kernel.element_chain import loop_text
from dualaxis.simulation.kernel.element_stages import pid_axis_el

__all__ = ["cache_dir", "dependencies", "kernel_for", "loop_sources"]

_HERE = Path(__file__).resolve().parent
_PACKAGE = _HERE.parent.parent  # src/dualaxis
_TEMPLATE = _HERE / "loop_template.py"
_LOCK = threading.Lock()
_BUILT: dict[tuple[Any, ...], Any] = {}


def cache_dir() -> Path:
    """Where generated loops (and numba's cache of them) live; created if missing."""
    env = os.environ.get("DUALAXIS_CACHE_DIR")
    if env:
        candidates = [Path(env)]
    else:
        xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        candidates = [Path(xdg) / "dualaxis" / "kernels"]
    candidates.append(Path(tempfile.gettempdir()) / f"dualaxis-kernels-{os.getuid()}")
    for d in candidates:
        try:
            d.mkdir(parents=True, exist_ok=True)
            probe = d / f".probe-{os.getpid()}"
            probe.write_text("")
            probe.unlink()
            return d
        except OSError:
            continue
    raise OSError("no writable directory for the compiled kernels; set DUALAXIS_CACHE_DIR")


def _code_names(code: types.CodeType) -> set[str]:
    """The global (and attribute) names a code object and its nested ones use."""
    names = set(code.co_names)
    for c in code.co_consts:
        if isinstance(c, types.CodeType):
            names |= _code_names(c)
    return names


def _imports_of(path: Path) -> dict[str, str]:
    """``{local name: module}`` of the ``from M import name [as local]`` of a source file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                out[alias.asname or alias.name] = node.module
    return out


def _module_file(name: str) -> Path | None:
    spec = importlib.util.find_spec(name)
    origin = getattr(spec, "origin", None)
    return Path(origin).resolve() if origin else None


def dependencies(functions: Iterable[Any], root: Path = _PACKAGE) -> set[Path]:
    """The source files under ``root`` that the compiled ``functions`` depend on.

    Walks each function (a numba dispatcher's ``py_func``, or a plain function such as a
    ``register_jitable`` law) through the globals its code names, transitively: every
    function reached adds its file, a module of the package reached as a global adds its
    file, and any other global value (a constant) adds the file its defining module
    imported it from. Functions outside ``root`` (numpy, numba, math) end the walk.
    """
    root = root.resolve()
    files: set[Path] = set()
    seen: set[int] = set()
    imports: dict[Path, dict[str, str]] = {}
    stack = list(functions)
    while stack:
        fn = stack.pop()
        py = getattr(fn, "py_func", fn)
        if not isinstance(py, types.FunctionType) or id(py) in seen:
            continue
        seen.add(id(py))
        source = inspect.getsourcefile(py)
        path = Path(source).resolve() if source else None
        if path is None or not path.is_relative_to(root):
            continue
        files.add(path)
        for name in sorted(_code_names(py.__code__)):
            if name not in py.__globals__:
                continue  # an attribute name, a builtin or a local of a nested scope
            value = py.__globals__[name]
            if isinstance(value, types.ModuleType):
                mod_file = getattr(value, "__file__", None)
                if mod_file and Path(mod_file).resolve().is_relative_to(root):
                    files.add(Path(mod_file).resolve())
            elif isinstance(value, types.FunctionType) or hasattr(value, "py_func"):
                stack.append(value)
            else:
                if path not in imports:
                    imports[path] = _imports_of(path)
                origin = imports[path].get(name)
                origin_file = _module_file(origin) if origin else None
                if origin_file is not None and origin_file.is_relative_to(root):
                    files.add(origin_file)
    return files


_PROBE: list[Any] = []


def _template() -> Any:
    """The template loaded once as a module of its own (never run: its functions are
    only walked by :func:`dependencies`)."""
    if not _PROBE:
        spec = importlib.util.spec_from_file_location("_dualaxis_loop_template", _TEMPLATE)
        if spec is None or spec.loader is None:  # pragma: no cover - defensive
            raise ImportError(f"cannot load the loop template {_TEMPLATE}")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        _PROBE.append(module)
    return _PROBE[0]


def loop_sources(stage: CompiledStage, elements: tuple = ()) -> list[Path]:
    """The source files the generated loop of ``stage`` (and of the axis elements'
    compiled updates ``elements``, :class:`~dualaxis.axis_elements.CompiledElement`) is
    compiled from, sorted."""
    template = _template()
    fns = [template.kernel, stage.init, stage.update]
    if stage.couple is not None:
        fns.append(stage.couple)
    fns += [f for el in elements for f in (el.init, el.update)]
    if elements:
        fns.append(pid_axis_el)
    return sorted(dependencies(fns))


def _digest(stage: CompiledStage, elements: tuple = (), text: str = "") -> str:
    h = hashlib.sha256()
    h.update(numba.__version__.encode())
    for f in loop_sources(stage, elements):
        h.update(str(f.relative_to(_PACKAGE) if f.is_relative_to(_PACKAGE) else f.name).encode())
        h.update(f.read_bytes())
    own = (
        (stage.init, stage.update)
        if stage.couple is None
        else (stage.init, stage.update, stage.couple)
    )
    for fn in (*own, *(f for el in elements for f in (el.init, el.update))):
        py = getattr(fn, "py_func", fn)
        h.update(f"{py.__module__}.{py.__qualname__}".encode())
    if elements:
        h.update(text.encode())
    return h.hexdigest()[:20]


def kernel_for(
    stage: CompiledStage, kind: str, elements: tuple = (), element_kinds: tuple[str, ...] = ()
) -> Any:
    """The compiled loop (the template's ``kernel``) with ``stage`` as its compensator and
    the axis elements' compiled updates ``elements`` chained in order
    (:mod:`.element_chain`), one generated copy per combination."""
    key: tuple[Any, ...] = (
        stage.init, stage.update, stage.couple, *((el.init, el.update) for el in elements)
    )  # fmt: skip
    with _LOCK:
        if key in _BUILT:
            return _BUILT[key]
        text = loop_text(_TEMPLATE.read_text(encoding="utf-8"), len(elements))
        parts = [kind, *element_kinds] if elements else [kind]
        safe = "".join(ch if ch.isalnum() else "_" for ch in "_".join(parts)) or "compensator"
        name = f"dualaxis_loop_{safe}_{_digest(stage, elements, text)}"
        path = cache_dir() / f"{name}.py"
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            # Atomic, so that a concurrent process never imports half a file; the same
            # name always holds the same text, so a race only writes it twice.
            tmp = path.with_name(f".{name}.{os.getpid()}.tmp")
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:  # pragma: no cover - defensive
            raise ImportError(f"cannot load the generated loop {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        # Bound before the first call, when numba compiles (or loads) the loop.
        setattr(module, "compensator_init", stage.init)  # noqa: B010 - a dynamic module
        setattr(module, "compensator_update", stage.update)  # noqa: B010
        if stage.couple is not None:  # a compensator that distributes its output itself
            setattr(module, "compensator_couple", stage.couple)  # noqa: B010
        for i, el in enumerate(elements):
            setattr(module, f"element_init_{i}", el.init)
            setattr(module, f"element_update_{i}", el.update)
        _BUILT[key] = module.kernel
        return module.kernel
