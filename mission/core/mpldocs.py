"""The ``mission`` command's processes skip matplotlib's import-time property lists (docstrings).

matplotlib 3.11 writes the list of an artist's settable properties into docstrings at import,
through one function, ``matplotlib.artist.kwdoc``: every ``Artist`` subclass's generated
``set()`` gets it appended to its ``__doc__``, and every ``%(Line2D:kwdoc)s``-style field of
the docstrings that ``matplotlib._docstring.interpd`` fills (``Axes.plot``, ``Line2D.__init__``,
the patches...) is filled with it. ``kwdoc`` builds the list with ``ArtistInspector``: every
setter's docstring cleaned (``inspect.cleandoc``) and searched with regular expressions, ~120
times in an import of ``mission.plots.figures``. The figure worker of ``mission plan``
(``mission.plots.figurejobs``: forked from the command, and its twin forked from it once
matplotlib is imported) pays that import, and nobody reads those docstrings there: skipping
them cuts the worker's imports from 0.60 to 0.43 s of CPU (medians of 9 interleaved runs of
``bench/plan_imports.py --ref main``, minima 0.39 -> 0.29 s; busy shared 2-core machine,
matplotlib 3.11.2, 2026-12-21).

:func:`skip_matplotlib_kwdoc` (called by ``mission.cli.main.entry``, the console script, never
on ``import mission``) adds an import hook (:class:`~mission.core.checkedpatch.CheckedPatch`):
when matplotlib imports ``matplotlib._docstring`` and ``matplotlib.artist``, both files of a
version this was checked against (:data:`CHECKED`: the version, ``matplotlib._version.version``,
and both files' SHA-256), the name ``kwdoc`` of ``matplotlib.artist`` (the real function,
checked by its module and name) is rebound to :func:`_no_property_list` after the module ran,
which returns one line (:data:`NOTE`) and reads nothing. The processes forked from the command
inherit the patched modules.

Why that changes docstrings only (read in the checked files, and every use of ``kwdoc`` in
matplotlib and mpl_toolkits 3.11.2):

- ``kwdoc`` has two callers, both writing its result into a docstring: ``artist.py`` line 191
  (``Artist._update_set_signature_and_docstring``, which ``__init_subclass__`` calls at line
  143: ``cls.set.__doc__ = "..." + kwdoc(cls)``) and ``_docstring.py`` line 83
  (``_ArtistKwdocLoader.__missing__``, the mapping of ``interpd``: it imports ``kwdoc`` from
  ``matplotlib.artist`` at each call, line 77, so it sees the rebinding). No module imports
  ``kwdoc`` by name; the rest of matplotlib uses it only as ``%(Name:kwdoc)s`` fields in
  docstrings and in the two docstring templates of ``quiver.py`` (lines 238 and 916, formatted
  at lines 272 and 917 and registered as the ``quiver_doc`` / ``barbs_doc`` docstring fields).
- The ``set()`` signature, the one thing with behaviour there, is built before the docstring
  (lines 161-165) from ``ArtistInspector(cls).get_setters()`` (line 1594), which never calls
  ``kwdoc``. The loader still finds the class of a field (lines 78-82, ``KeyError`` for an
  unknown one) and caches a value per key (line 83), as before: only the value is :data:`NOTE`.
- ``kwdoc`` itself only reads: ``ArtistInspector`` of a class (its memos ``is_alias`` and
  ``number_of_parameters``, lines 1621 and 1615, are pure functions of a method, which the
  signature's ``get_setters`` fills for the same methods) and ``rcParams['docstring.hardcopy']``.
- A text filled in is never parsed again for anything but a docstring: ``interpd`` and
  ``Substitution`` (``_docstring.py`` lines 68 and 124) fill a template once with values as
  they are; ``_add_data_doc`` (``__init__.py`` line 1411) replaces its placeholder and logs
  (at DEBUG) whether the template had it; ``pyplot``'s note and ``_api.deprecation`` add text;
  ``ArtistInspector.get_valid_values`` reads setters' docstrings, and the one setter with a
  field (``table.Cell.set_text_props``, ``table.py`` line 181) has neither an ``ACCEPTS:`` nor a
  ``kwargs :`` line in either text: its answer, ``'unknown'``, only goes into printed lists
  (``setp``, ``kwdoc``).

``Artist``'s own ``set()`` docstring is written while ``artist.py`` runs (line 1938), with the
real ``kwdoc``. ``help()`` and ``matplotlib.artist.kwdoc()`` in these processes show
:data:`NOTE` instead of the lists; the command calls neither. Any other matplotlib, a changed
file, a module imported before the hook, or any surprise in the hook: matplotlib imports as it
always does.

Another matplotlib version: read every use of ``kwdoc`` (``grep -rn kwdoc`` in matplotlib and
mpl_toolkits) again, and only if they still write docstrings only, add the version with the two
files' ``sha256sum`` to :data:`CHECKED`, then run tests/mission/core/test_mpldocs.py.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import ModuleType
from typing import Any

from mission.core.checkedpatch import CheckedPatch, install

CHECKED: Mapping[str, Mapping[str, str]] = {
    "3.11.2": {
        "matplotlib._docstring": "bbdc89a2b262748f24d56f12d3548832a36687954e31573e02ac844bae8411d9",
        "matplotlib.artist": "c55a81d86db60ab7b22fcd6e70401aa84558de5d1ba6e40a16c60f6f1f03be7a",
    },
}
"""matplotlib version -> module -> SHA-256 of its source file, as read and tested
(tests/mission/core/test_mpldocs.py); any other file is left alone."""

NOTE = "Properties: not listed in this process (mission.core.mpldocs)."
"""What the property lists read in the command's processes (no ``%``: it is a field's value)."""

_ARTIST = "matplotlib.artist"
_READ = "matplotlib._docstring"


def _no_property_list(artist: Any) -> str:
    """Stands in for ``matplotlib.artist.kwdoc``: :data:`NOTE`, whatever the artist."""
    return NOTE


class _SkipKwdoc(CheckedPatch):
    """The hook: rebinds ``matplotlib.artist.kwdoc`` after ``matplotlib.artist`` ran, if
    ``matplotlib._docstring`` (its other caller) ran from its checked file too."""

    VERSION_AT = ("matplotlib._version", "version")

    def _rebind(self, name: str, module: ModuleType) -> bool:
        if name != _ARTIST or _READ not in self.ran:
            return False
        real = module.__dict__.get("kwdoc")
        if getattr(real, "__module__", None) != _ARTIST or \
                getattr(real, "__qualname__", None) != "kwdoc":
            return False
        module.kwdoc = _no_property_list
        return True


def skip_matplotlib_kwdoc(checked: Mapping[str, Mapping[str, str]] = CHECKED
                          ) -> _SkipKwdoc | None:
    """Install the hook (first on ``sys.meta_path``) before matplotlib is imported; returns it,
    or None if ``matplotlib.artist`` or ``matplotlib._docstring`` is already imported (too
    late: nothing done)."""
    return install(_SkipKwdoc(checked))
