"""A patch of a third-party module applied only to the exact source file it was read against.

The ``mission`` command skips work that libraries do at import for their docstrings alone
(``mission.core.scipydocs``, ``mission.core.mpldocs``). Each such patch rebinds a name in a
library module after the module ran, and its proof that this changes docstrings only is a
reading of those files: it holds for those files and no others. :class:`CheckedPatch` is the
``sys.meta_path`` finder they share: for a module it was checked against (its ``checked``:
the library's version and every file's SHA-256) it finds the module's spec as the rest of
``sys.meta_path`` would, checks the version and the file's hash, and once the module ran, calls
the subclass's :meth:`CheckedPatch._rebind`. Another version, another file, a loader that is not
a plain source file, a module imported before the hook, or any surprise in the hook itself:
nothing is done, and the library imports as it always does (its own errors go up unchanged).

A subclass names the library's version attribute (:attr:`CheckedPatch.VERSION_AT`) and does its
rebinding in ``_rebind``; :func:`install` puts it first on ``sys.meta_path``.
"""

from __future__ import annotations

import sys
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from importlib.machinery import ModuleSpec, SourceFileLoader
from types import ModuleType
from typing import TypeVar


class CheckedPatch(ABC):
    """A ``sys.meta_path`` finder: finds the checked modules as the rest of ``sys.meta_path``
    would, and after one ran from its checked file, lets :meth:`_rebind` patch it.

    ``checked``: library version -> module name -> SHA-256 of the module's source file (every
    file the patch's proof reads; a module with nothing to rebind is checked all the same, and
    listed in :attr:`ran`)."""

    VERSION_AT: tuple[str, str] = ("", "")
    """(module, attribute) holding the library's version string, read from ``sys.modules``
    when a checked module is looked up (so that module must be imported before any of them)."""

    def __init__(self, checked: Mapping[str, Mapping[str, str]]) -> None:
        self._checked = checked
        self._pending = set(modules(checked))
        self.ran: list[str] = []
        """The checked modules that ran from their checked file (in import order)."""
        self.patched: list[str] = []
        """The modules :meth:`_rebind` patched (tests read it)."""

    @abstractmethod
    def _rebind(self, name: str, module: ModuleType) -> bool:
        """Patch ``module`` (named ``name``), which just ran from its checked file; return
        whether it was patched. Raising leaves the module as it is (and unlisted)."""

    def find_spec(self, name: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> ModuleSpec | None:
        if name not in self._pending:
            return None
        self._pending.discard(name)  # once: a failed or refused module is not tried again
        try:
            return self._hooked_spec(name, path, target)
        except Exception:  # a surprise in the hook: the library imports as usual
            return None

    def _version(self) -> str | None:
        module, attribute = self.VERSION_AT
        version = getattr(sys.modules.get(module), attribute, None)
        return version if isinstance(version, str) else None

    def _hooked_spec(self, name: str, path: Sequence[str] | None,
                     target: ModuleType | None) -> ModuleSpec | None:
        version = self._version()
        want = None if version is None else self._checked.get(version, {}).get(name)
        if want is None:
            return None
        spec = None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                break
        loader = None if spec is None else spec.loader
        if type(loader) is not SourceFileLoader or spec.origin is None:
            return None
        import hashlib

        with open(spec.origin, "rb") as f:
            if hashlib.sha256(f.read()).hexdigest() != want:
                return None
        run = loader.exec_module

        def exec_then_rebind(module: ModuleType) -> None:
            run(module)  # the library's own errors go up unchanged
            self.ran.append(name)
            try:
                if self._rebind(name, module):
                    self.patched.append(name)
            except Exception:
                pass

        loader.exec_module = exec_then_rebind  # type: ignore[method-assign]  # this spec's own
        return spec


def modules(checked: Mapping[str, Mapping[str, str]]) -> set[str]:
    """Every module named in ``checked`` (any version)."""
    return {name for files in checked.values() for name in files}


Hook = TypeVar("Hook", bound=CheckedPatch)


def install(hook: Hook) -> Hook | None:
    """Put ``hook`` first on ``sys.meta_path`` and return it; None (nothing done) if one of its
    modules is already imported (too late)."""
    if any(name in sys.modules for name in hook._pending):
        return None
    sys.meta_path.insert(0, hook)
    return hook
