"""The user cache: derived data that is expensive to compute and cheap to recompute.

Entries are JSON files named by the SHA-256 of everything they depend on, so a stale
entry can never be read for other inputs; they are written atomically, and an entry that
cannot be read or parsed is recomputed (a cache is never a source of errors). The folder
is ``$THROWPLAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/throwplan``, else
``~/.cache/throwplan``; where it cannot be written the caller just recomputes.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from throwplan._atomic import write_text_atomic
from throwplan.errors import ThrowplanError


def cache_dir() -> Path:
    """The folder of the user cache (not created here)."""
    explicit = os.environ.get("THROWPLAN_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "throwplan"


def fingerprint(content: Any) -> str:
    """SHA-256 hex digest of JSON-ready content (keys sorted)."""
    text = json.dumps(content, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _path(kind: str, key: str) -> Path:
    return cache_dir() / kind / f"{key}.json"


def load(kind: str, key: str) -> Any | None:
    """The cached value of (kind, key), or None when absent or unreadable."""
    try:
        return json.loads(_path(kind, key).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def store(kind: str, key: str, value: Any) -> bool:
    """Write value for (kind, key) atomically; False (and nothing raised) when the cache
    folder cannot be written."""
    path = _path(kind, key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, json.dumps(value))
    except (OSError, ThrowplanError):
        return False
    return True
