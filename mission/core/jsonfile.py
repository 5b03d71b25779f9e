"""Strict JSON for the files people give us (scenarios, ``.plan`` files).

``json.loads`` accepts what a careful reader should not: NaN/Infinity literals, an object that
lists the same key twice (the last silently wins), nesting deep enough to raise RecursionError,
integer literals too long to convert to a float. ``load_text`` / ``load_file`` refuse each with
a ``ScenarioError`` that names the file and, where there is one, the field path. (Nesting the
reader survives is harmless: the parsers only descend into the fields they know, and a message
shows a value's repr safely.)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from mission.core.errors import ScenarioError

MAX_FILE_BYTES = 200 * 1024 * 1024
"""Largest file read (a scenario with 10,000 POIs is about 1 MB)."""

_MAX_INT_DIGITS = 30


class _DupDict(dict):
    """An object that listed ``dups`` more than once."""

    dups: list[str]


class _ConstantError(Exception):
    pass


def load_file(path: str | Path) -> tuple[Any, str]:
    """Read and parse ``path``; return (data, source name for messages)."""
    p = Path(path)
    src = p.name or str(p)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError.at(src, "", None, f"file is {size / 2**20:.0f} MiB (limit "
                                                  f"{MAX_FILE_BYTES / 2**20:.0f} MiB)")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as e:
        raise ScenarioError.at(src, "", None, f"no such file: {p}") from e
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError.at(src, "", None, f"cannot read {p}: {e}") from e
    return load_text(text, src), src


def load_text(text: str, source: str = "") -> Any:
    """Parse JSON text strictly (see the module docstring)."""
    dups: list[bool] = []
    try:
        data = json.loads(text, parse_constant=_reject_constant, parse_int=_parse_int,
                          object_pairs_hook=lambda pairs: _pairs(pairs, dups))
    except json.JSONDecodeError as e:
        raise ScenarioError.at(source, "", None, f"malformed JSON at line {e.lineno} column "
                                                 f"{e.colno}: {e.msg}") from e
    except _ConstantError as e:
        raise ScenarioError.at(source, "", None, f"{e.args[0]} is not a number JSON allows "
                                                 "(NaN/Infinity)") from e
    except RecursionError as e:
        raise ScenarioError.at(source, "", None, "nested too deeply (arrays/objects about "
                                                 f"{sys.getrecursionlimit()} levels deep)") from e
    except (ValueError, OverflowError) as e:  # e.g. CPython's int digit limit
        raise ScenarioError.at(source, "", None, f"malformed JSON: {e}") from e
    if dups:
        path, key = _first_duplicate(data)
        where = f"{path}.{key}" if path else key
        raise ScenarioError.at(source, "", None, f"{where}: duplicate key (the object lists "
                                                 "it more than once)")
    return data


def _reject_constant(name: str) -> Any:
    raise _ConstantError(name)


def _parse_int(text: str) -> int | float:
    # a 400-digit literal becomes a float (inf or huge): the field check then names it
    return int(text) if len(text) <= _MAX_INT_DIGITS else float(text)


def _pairs(pairs: list[tuple[str, Any]], seen_dups: list[bool]) -> dict[str, Any]:
    d: dict[str, Any] = dict(pairs)
    if len(d) == len(pairs):
        return d
    keys: set[str] = set()
    dup = next(k for k, _ in pairs if k in keys or keys.add(k))
    out = _DupDict(d)
    out.dups = [dup]
    seen_dups.append(True)
    return out


def _first_duplicate(data: Any) -> tuple[str, str]:
    """(path, key) of the first object, in document order, that listed a key twice."""
    stack: list[tuple[Any, tuple | None]] = [(data, None)]  # node, (parent trail, key)
    while stack:
        node, trail = stack.pop()
        if isinstance(node, _DupDict):
            return _path(trail), node.dups[0]
        children = node.items() if isinstance(node, dict) else enumerate(node)
        stack.extend((v, (trail, k)) for k, v in reversed(list(children))
                     if isinstance(v, dict | list))
    return "", ""


def _path(trail: tuple | None) -> str:
    parts: list[str] = []
    while trail is not None:
        trail, key = trail
        parts.append(f"[{key}]" if isinstance(key, int) else f".{key}")
    return "".join(reversed(parts)).lstrip(".")
