"""The ``mission`` command's process lets scipy's array-API layer take numpy's lazy submodules
when they are used, not at import (0.05-0.08 s of CPU).

numpy 2 loads most of its public submodules on first attribute access (``numpy.__getattr__``:
``numpy.f2py``, ``numpy.testing``, ``numpy.ma``, ``numpy.random``, ``numpy.polynomial``,
``numpy.char``, ``numpy.rec``, ``numpy.strings``, ``numpy.ctypeslib``, ``numpy.core``...).
scipy 1.17's vendored ``array_api_compat`` builds its numpy namespace
(``scipy._lib.array_api_compat.numpy``, what scipy's array-API code calls ``xp`` for numpy
arrays) with ``_internal.clone_module("numpy", globals())``: ``from numpy import *`` and a
``hasattr`` of every name of ``dir(numpy)``, so it imports every one of those submodules, which
the first ``import scipy.ndimage`` (or ``scipy.optimize``...) pays: ``scipy.ndimage``'s import
takes 0.15-0.17 s of CPU with it, 0.06-0.07 s without, and the imports of all the planner's
stages 0.60-0.68 s against 0.52-0.62 (four interleaved runs, 2026-12-21, scipy 1.17.1, numpy
2.4.6: ``numpy.ma``, ``random`` and ``polynomial`` are imported later by other modules anyway;
``f2py``, ``testing``, ``char``, ``rec``, ``strings``, ``ctypeslib`` and ``core`` never are).

:func:`clone_numpy_lazily` (called by ``mission.cli.main.entry``, never on ``import mission``)
adds an import hook (:class:`~mission.core.checkedpatch.CheckedPatch`): when scipy imports
``array_api_compat._internal`` and ``array_api_compat.numpy`` and both are files this was
checked against (:data:`CHECKED`), ``_internal``'s ``clone_module`` is rebound, after the module
ran, to one that does the same for every call but ``clone_module("numpy", ...)`` from the
checked ``array_api_compat.numpy`` file under a numpy of :data:`NUMPY_CHECKED`. For that call it
copies the same names from numpy except the submodules numpy has not loaded yet, which it lists
in the returned names all the same and serves from a module ``__getattr__`` put into the
namespace: the first access of ``xp.testing`` (say) gets ``numpy.testing`` (imported then, by
``getattr(numpy, "testing")``, as the clone's ``hasattr`` did) and keeps it in the namespace.

Why nothing else changes (read in the checked files, numpy 2.4.6's ``__init__.py`` and every use
of the namespace in scipy 1.17.1):

- ``clone_module`` (``_internal.py`` line 56) fills the namespace with ``from numpy import *``
  (every name of ``numpy.__all__``, which holds the submodules' names, plus the
  ``__builtins__`` that ``exec`` adds) and with every public name of ``dir(numpy)`` that
  ``hasattr`` finds, and returns the names it put there, which ``array_api_compat.numpy``
  (line 9) keeps in its ``__all__``. The replacement puts the same ``__builtins__`` there
  (``exec`` of nothing into the same dictionary), the same objects under every other name, and
  returns the same names; ``__all__``, ``dir()`` (the module's ``__dir__`` returns
  ``__all__``), attribute access and ``from ... import *`` (which takes each ``__all__`` name
  through ``__getattr__``) see the same names and the same module objects.
- numpy's ``__getattr__`` for those names only imports the submodule and returns it (numpy
  ``__init__.py`` lines 704-765); it is what the namespace's ``__getattr__`` calls, at first
  use instead of at import. Importing a submodule later gives the same module (one per
  process).
- ``array_api_compat.numpy`` then overwrites ``fft`` and ``linalg`` with its own submodules
  (lines 12-25; ``numpy.linalg`` is loaded by numpy itself, ``numpy.fft`` by the namespace's
  own ``fft``'s clone, ``clone_module("numpy.fft")``, which is not changed). The namespace has no
  other module ``__getattr__``. scipy reads no submodule through ``xp`` outside its test
  helpers (``xp.testing`` in ``_lib/_array_api.py``'s ``xp_assert_*``), which still get it.

A module that is not the checked file, another scipy or numpy, a module imported before the
hook, or any surprise in the hook: scipy clones numpy as it always does. Another version: read
``clone_module``, ``array_api_compat/numpy/__init__.py`` and numpy's ``__getattr__`` again,
add the versions and the files' ``sha256sum``, then run tests/mission/core/test_scipyclone.py.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence
from importlib.machinery import ModuleSpec
from types import ModuleType
from typing import Any

from mission.core.checkedpatch import CheckedPatch, install

_INTERNAL = "scipy._lib.array_api_compat._internal"
_NAMESPACE = "scipy._lib.array_api_compat.numpy"

CHECKED: Mapping[str, Mapping[str, str]] = {
    "1.17.1": {
        _INTERNAL: "b582646b123157110b62fa3d24ad9480208904cc34d498959a89932235693395",
        _NAMESPACE: "4b9f95cd1b574baadee5b3b2e31b55dd17d82a4f4043027be2f3218a240ac496",
    },
}
"""scipy version -> module -> SHA-256 of its source file, as read and tested
(tests/mission/core/test_scipyclone.py); any other file is left alone."""

NUMPY_CHECKED = frozenset({"2.4.6"})
"""numpy versions whose ``__getattr__`` and ``__numpy_submodules__`` were read."""


def unloaded_submodules(numpy: ModuleType) -> frozenset[str]:
    """The public submodules ``numpy`` loads on first access and has not loaded yet."""
    names = getattr(numpy, "__numpy_submodules__", None)
    if not isinstance(names, (set, frozenset)):
        return frozenset()
    return frozenset(n for n in names if isinstance(n, str) and n not in numpy.__dict__)


def _namespace_getattr(namespace: dict[str, Any], numpy: ModuleType,
                       lazy: frozenset[str]) -> Callable[[str], Any]:
    name_of = namespace.get("__name__", _NAMESPACE)

    def first_use(name: str) -> Any:
        if name not in lazy:
            raise AttributeError(f"module {name_of!r} has no attribute {name!r}")
        value = getattr(numpy, name)  # numpy imports the submodule, as the clone's hasattr did
        namespace[name] = value
        return value

    return first_use


def clone_numpy(globals_: dict[str, Any]) -> list[str]:
    """``clone_module("numpy", globals_)`` with numpy's unloaded submodules served on first use
    (the names returned are the same)."""
    numpy = importlib.import_module("numpy")
    lazy = unloaded_submodules(numpy)
    objs: dict[str, Any] = {}
    exec("", objs)  # the __builtins__ entry that clone_module's exec adds
    for n in numpy.__all__:  # from numpy import *
        if n not in lazy:
            objs[n] = getattr(numpy, n)
    later = [n for n in numpy.__all__ if n in lazy]
    for n in dir(numpy):
        if n.startswith("_"):
            continue
        if n in lazy:
            later.append(n)
        elif hasattr(numpy, n):
            objs[n] = getattr(numpy, n)
    globals_.update(objs)
    if lazy:
        globals_["__getattr__"] = _namespace_getattr(globals_, numpy, lazy)
    return list(objs) + [n for n in dict.fromkeys(later) if n not in objs]


class _CloneLazily(CheckedPatch):
    """The hook: rebinds the checked ``_internal``'s ``clone_module`` after it ran."""

    VERSION_AT = ("scipy", "__version__")

    def __init__(self, checked: Mapping[str, Mapping[str, str]]) -> None:
        super().__init__(checked)
        self.found: list[str] = []
        """The checked modules found as their checked file (before they run)."""
        self.lazy_clones = 0
        """How many clones of numpy left submodules to first use (tests read it)."""

    def _hooked_spec(self, name: str, path: Sequence[str] | None,
                     target: ModuleType | None) -> ModuleSpec | None:
        spec = super()._hooked_spec(name, path, target)
        if spec is not None:
            self.found.append(name)
        return spec

    def _rebind(self, name: str, module: ModuleType) -> bool:
        if name != _INTERNAL:
            return False
        original = module.__dict__.get("clone_module")
        if not callable(original) or getattr(original, "__module__", None) != _INTERNAL:
            return False

        def clone_module(mod_name: str, globals_: dict[str, object]) -> list[str]:
            numpy = sys.modules.get("numpy")
            if (mod_name != "numpy" or globals_.get("__name__") != _NAMESPACE
                    or _NAMESPACE not in self.found or numpy is None
                    or getattr(numpy, "__version__", None) not in NUMPY_CHECKED):
                return original(mod_name, globals_)
            names = clone_numpy(globals_)  # type: ignore[arg-type]
            self.lazy_clones += 1
            return names

        clone_module.__doc__ = original.__doc__
        module.clone_module = clone_module
        return True


def clone_numpy_lazily(checked: Mapping[str, Mapping[str, str]] = CHECKED
                       ) -> _CloneLazily | None:
    """Install the hook (first on ``sys.meta_path``) before scipy is imported; returns it, or
    None if scipy's array-API modules are already imported (too late: nothing done)."""
    return install(_CloneLazily(checked))
