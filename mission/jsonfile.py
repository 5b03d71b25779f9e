"""Strict JSON for the files people give us (scenarios, ``.plan`` files).

``json.loads`` accepts what a careful reader should not: NaN/Infinity literals, an object that
lists the same key twice (the last silently wins), nesting deep enough to raise RecursionError,
integer literals too long to convert to a float. ``load_text`` / ``load_file`` refuse each with a
``ScenarioError`` that names the file and, where there is one, the field path.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mission.errors import ScenarioError

MAX_DEPTH = 64
"""Deepest nesting of arrays/objects accepted (our formats need 5)."""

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
    try:
        data = json.loads(text, parse_constant=_reject_constant, parse_int=_parse_int,
                          object_pairs_hook=_pairs)
    except json.JSONDecodeError as e:
        raise ScenarioError.at(source, "", None, f"malformed JSON at line {e.lineno} column "
                                                 f"{e.colno}: {e.msg}") from e
    except _ConstantError as e:
        raise ScenarioError.at(source, "", None, f"{e.args[0]} is not a number JSON allows "
                                                 "(NaN/Infinity)") from e
    except RecursionError as e:
        raise ScenarioError.at(source, "", None, f"nested too deeply (limit {MAX_DEPTH} "
                                                 "levels)") from e
    except (ValueError, OverflowError) as e:  # e.g. CPython's int digit limit
        raise ScenarioError.at(source, "", None, f"malformed JSON: {e}") from e
    _check_tree(data, source)
    return data


def _reject_constant(name: str) -> Any:
    raise _ConstantError(name)


def _parse_int(text: str) -> int | float:
    # a 400-digit literal becomes a float (inf or huge): the field check then names it
    return int(text) if len(text) <= _MAX_INT_DIGITS else float(text)


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    d: dict[str, Any] = {}
    dups: list[str] = []
    for k, v in pairs:
        if k in d and k not in dups:
            dups.append(k)
        d[k] = v
    if not dups:
        return d
    out = _DupDict(d)
    out.dups = dups
    return out


def _check_tree(data: Any, source: str) -> None:
    """Duplicate keys and depth, in document order, without recursion."""
    stack: list[tuple[Any, str, int]] = [(data, "", 1)]
    while stack:
        node, path, depth = stack.pop()
        if not isinstance(node, dict | list):
            continue
        if depth > MAX_DEPTH:
            raise ScenarioError.at(source, path or "(top level)", None,
                                   f"nested more than {MAX_DEPTH} levels deep")
        if isinstance(node, _DupDict):
            key = node.dups[0]
            where = f"{path}.{key}" if path else key
            raise ScenarioError.at(source, "", None, f"{where}: duplicate key (the object "
                                                     "lists it more than once)")
        items = (node.items() if isinstance(node, dict)
                 else ((f"[{i}]", v) for i, v in enumerate(node)))
        children = []
        for k, v in items:
            if isinstance(v, dict | list):
                sub = (f"{path}{k}" if k.startswith("[") and isinstance(node, list)
                       else (f"{path}.{k}" if path else k))
                children.append((v, sub, depth + 1))
        stack.extend(reversed(children))
