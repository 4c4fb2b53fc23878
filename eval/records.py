"""The episode records of a run: JSON-ready values, the ``episodes.jsonl`` file, provenance.

``episodes.jsonl`` holds one JSON object per finished episode. :class:`EpisodeLog` appends a
line, flushes it and fsyncs the file as soon as an episode ends, so a run that is killed
keeps every finished episode; :func:`read_episodes` reads it back and drops a last line cut
by the kill. The runner, the summaries and the reports all read and write records through
this module.
"""

from __future__ import annotations

import json
import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["EpisodeLog", "jsonable", "read_episodes", "versions"]

_PACKAGES = ("lc-envs", "numpy", "scipy", "mujoco", "pin", "gymnasium", "stable-baselines3", "torch", "matplotlib")


def jsonable(value: Any) -> Any:
    """JSON-ready copy: NumPy types to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def read_episodes(path: Path) -> list[dict[str, Any]]:
    """The records of an ``episodes.jsonl``; a last line cut by an interruption is dropped.

    Raises:
        ValueError: if a line other than the last is not valid JSON.
    """
    if not path.exists():
        return []
    records = []
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                break  # the episode being written when the run was stopped
            raise ValueError(f"{path}: line {i + 1} is not valid JSON") from None
    return records


class EpisodeLog:
    """Appends records to ``episodes.jsonl``, each flushed and fsynced before the next.

    Opening rewrites the file with the given records only, which drops a line cut by an
    interruption; use it as a context manager.
    """

    def __init__(self, path: Path, keep: list[dict[str, Any]]):
        self.path = path
        with path.open("w", encoding="utf-8") as sink:
            for rec in keep:
                sink.write(json.dumps(rec) + "\n")
        self._sink = path.open("a", encoding="utf-8")

    def append(self, record: dict[str, Any]) -> None:
        self._sink.write(json.dumps(record) + "\n")
        self._sink.flush()
        os.fsync(self._sink.fileno())

    def close(self) -> None:
        self._sink.close()

    def __enter__(self) -> EpisodeLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def versions() -> dict[str, str]:
    """Python and the versions of the packages the results depend on."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
