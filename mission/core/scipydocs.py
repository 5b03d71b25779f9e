"""The ``mission`` command's process skips scipy's import-time docstring notes (0.12-0.2 s CPU).

scipy 1.17 decorates several hundred functions at import with decorators that only add a note
to ``__doc__``: ``scipy._lib._array_api.xp_capabilities`` (the "Array API Standard Support"
table), ``scipy._lib._util._apply_over_batch`` (the batching note of ``scipy.linalg``),
``_util._transition_to_rng`` and ``scipy._lib.deprecation._deprecate_positional_args`` (the
deprecation admonitions). Each parses the function's whole docstring with
``scipy._lib._docscrape.FunctionDoc``, appends its note and renders the docstring again: the
imports of one ``mission plan`` run parse ~400 docstrings. Skipping that cuts the start-up and
import CPU of the command's main process by 0.12-0.2 s, 15-22 % (0.81 -> 0.66 s, 0.88 -> 0.69 s
in two runs of ``bench/plan_imports.py`` on the shared 2-core machine, scipy 1.17.1, 2026-12-21).
Nobody reads those docstrings in the command's process.

:func:`skip_scipy_doc_notes` (called by ``mission.cli.main.entry``, the console script, never
on ``import mission``) adds an import hook (:class:`~mission.core.checkedpatch.CheckedPatch`,
shared with ``mission.core.mpldocs``): when scipy imports one of the three modules, and
it is a file of a scipy version this was checked against (:data:`CHECKED`: the version and
every module's SHA-256), the module's name ``FunctionDoc`` (the real class, checked by
identity) is rebound to :class:`_DocAsIs` after the module ran. The decorators then leave each
docstring as it was (``help()`` in that process shows it without the notes), and nothing else
changes: these module globals are used only by the decorators' docstring code (read in the
checked files: ``_array_api`` line 845, ``_util`` 375 and 1222, ``deprecation`` 253; the
``_transition_to_rng`` rewrite only happens for a parameter named ``rng``, which
``_DocAsIs`` never lists). Any other scipy, a changed file, a module imported before the hook,
or any surprise in the hook itself: the hook does nothing and scipy imports as it always does.

Another scipy version: read every use of ``FunctionDoc`` in its three files again, and only if
they are still docstring-only add the version with the files' ``sha256sum`` to :data:`CHECKED`,
then run tests/mission/core/test_scipydocs.py.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from types import ModuleType
from typing import Any

from mission.core.checkedpatch import CheckedPatch, install

CHECKED: Mapping[str, Mapping[str, str]] = {
    "1.17.1": {
        "scipy._lib._array_api":
            "e7b6d08f877456b9d26af808267263f41f2870261951a19d9ff133301d15e1e2",
        "scipy._lib._util":
            "a9fefbc04d605f88abb7b905a72a2e510ad42223fdcfe049a4ea12c9455b89a2",
        "scipy._lib.deprecation":
            "d8a7aa4dd09499201cbf740ba13cc22b9be4056726265e566b0cf5155c6e2774",
    },
}
"""scipy version -> module -> SHA-256 of its source file, as read and tested
(tests/mission/core/test_scipydocs.py); any other file is left alone."""

_DOCSCRAPE = "scipy._lib._docscrape"


class _DocAsIs:
    """Stands in for ``FunctionDoc`` in the decorators: no sections (what they add is dropped),
    and rendered, the function's own docstring after a blank signature line (the decorators
    cut the first line)."""

    def __init__(self, func: Any, role: str = "func", doc: str | None = None,
                 config: Any = None) -> None:
        text = getattr(func, "__doc__", None) if doc is None else doc
        self._text = text if isinstance(text, str) else ""

    def __getitem__(self, key: str) -> list[Any]:
        return []

    def __setitem__(self, key: str, value: Any) -> None:
        pass

    def __str__(self) -> str:
        return "\n" + self._text


class _SkipDocNotes(CheckedPatch):
    """The hook (:class:`~mission.core.checkedpatch.CheckedPatch`): rebinds a checked module's
    ``FunctionDoc`` after it ran."""

    VERSION_AT = ("scipy", "__version__")

    def _rebind(self, name: str, module: ModuleType) -> bool:
        scraper = getattr(sys.modules.get(_DOCSCRAPE), "FunctionDoc", None)
        if scraper is None or module.__dict__.get("FunctionDoc") is not scraper:
            return False
        module.FunctionDoc = _DocAsIs
        return True


def skip_scipy_doc_notes(checked: Mapping[str, Mapping[str, str]] = CHECKED
                         ) -> _SkipDocNotes | None:
    """Install the hook (first on ``sys.meta_path``) before scipy is imported; returns it, or
    None if scipy's decorating modules are already imported (too late: nothing done)."""
    return install(_SkipDocNotes(checked))
