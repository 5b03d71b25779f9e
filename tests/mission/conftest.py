"""The mission tests' shared helpers (``qgc_paths``) sit in this folder, above the folders that
mirror the package: importable from every one of them."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
