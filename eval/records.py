"""The episode records of a run: JSON-ready values, the ``episodes.jsonl`` file, provenance.

``episodes.jsonl`` holds one JSON object per finished episode. :class:`EpisodeLog` appends a
line, flushes it and fsyncs the file as soon as an episode ends, so a run that is killed
keeps every finished episode; :func:`read_episodes` reads it back and drops a last line cut
by the kill. The runner, the summaries and the reports all read and write records through
this module.

A run's identity (:func:`run_identity`: the scenario, its cases with their environment and
controller keywords, the seeds, and a hash of every trained policy's files) is stored in
``run.json``; :func:`check_resume` refuses to add episodes to a directory whose identity or
records differ, and names the difference. :class:`RunLock` makes one process at a time the
writer of a run directory.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["EpisodeLog", "RunLock", "check_resume", "jsonable", "read_episodes", "read_run_info", "run_identity",
           "versions"]

#: the files of a trained policy whose contents belong to a run's identity
POLICY_FILES = ("config.json", "model.zip", "vecnormalize.npz")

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
        ValueError: if a line other than the last is not valid JSON, a line is not an episode
            record (an object with its case and seed), or two lines hold the same episode.
    """
    if not path.exists():
        return []
    records, seen = [], {}
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                break  # the episode being written when the run was stopped
            raise ValueError(f"{path}: line {i + 1} is not valid JSON") from None
        if not isinstance(record, dict) or not {"case", "seed", "metrics"} <= record.keys():
            raise ValueError(f"{path}: line {i + 1} is not an episode record (an object with case, seed and metrics)")
        key = (record["case"], record["seed"])
        if key in seen:
            raise ValueError(f"{path}: line {i + 1} repeats the episode of line {seen[key]} (case {key[0]!r}, "
                             f"seed {key[1]!r}); remove one of them")
        seen[key] = i + 1
        records.append(record)
    return records


def read_run_info(out_dir: Path) -> dict[str, Any]:
    """The contents of ``out_dir/run.json``.

    Raises:
        ValueError: naming the file if it is missing, not valid JSON or not an object.
    """
    path = out_dir / "run.json"
    if not path.exists():
        raise ValueError(f"{out_dir} has no run.json: not an lc-eval output directory")
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not valid JSON: {err}") from None
    if not isinstance(info, dict):
        raise ValueError(f"{path} does not hold a run description (a JSON object)")
    return info


class RunLock:
    """One writer per run directory: an exclusive lock on ``out_dir/.lock``, held while the run
    writes. The operating system releases it when the process ends, however it ends, so a
    crashed run leaves no lock behind (where ``fcntl`` is missing the lock is a no-op).

    Raises:
        ValueError: on entering, if another process holds the directory.
    """

    def __init__(self, out_dir: Path):
        self.path = out_dir / ".lock"
        self._file: io.TextIOWrapper | None = None

    def __enter__(self) -> RunLock:
        try:
            import fcntl
        except ImportError:  # not POSIX
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("a")
        try:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._file.close()
            self._file = None
            raise ValueError(f"another lc-eval is writing to {self.path.parent}; wait for it or choose another --out") \
                from None
        return self

    def __exit__(self, *exc) -> None:
        if self._file is not None:
            self._file.close()  # closing releases the lock
            self._file = None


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


def _policy_hash(directory: str) -> str:
    digest = hashlib.sha256()
    for name in POLICY_FILES:
        path = Path(directory) / name
        if path.exists():
            digest.update(name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def run_identity(scenario, seeds: list[int]) -> dict[str, Any]:
    """What makes two runs the same run: scenario, cases (keywords included), seeds, policies."""
    cases = [jsonable(dataclasses.asdict(c)) for c in scenario.cases]
    policies = {c.policy_dir: _policy_hash(c.policy_dir) for c in scenario.cases if c.policy_dir is not None}
    return {"scenario": scenario.name, "cases": cases, "seeds": list(seeds), "policies": policies}


def _difference(old: dict[str, Any], new: dict[str, Any]) -> str | None:
    if old["scenario"] != new["scenario"]:
        return f"scenario {old['scenario']!r} there, {new['scenario']!r} now"
    if old["seeds"] != new["seeds"]:
        return f"seeds {old['seeds']} there, {new['seeds']} now"
    before = {c["name"]: c for c in old["cases"]}
    after = {c["name"]: c for c in new["cases"]}
    if before.keys() != after.keys():
        return f"cases {sorted(before)} there, {sorted(after)} now"
    for name, case in after.items():
        for key, value in case.items():
            if before[name].get(key) != value:
                return f"case {name!r}: {key} {before[name].get(key)!r} there, {value!r} now"
    for directory, digest in new["policies"].items():
        if old.get("policies", {}).get(directory) != digest:
            return f"the files of policy {directory} changed since the run started"
    return None


def check_resume(out_dir: Path, identity: dict[str, Any]) -> None:
    """Raise ValueError naming the difference if ``out_dir`` holds another run than ``identity``.

    Checks ``run.json``'s identity and every record of ``episodes.jsonl`` (a case and seed of
    the run, with its keywords).
    """
    info = read_run_info(out_dir)
    if not isinstance(info.get("identity"), dict):
        raise ValueError(f"--resume: {out_dir / 'run.json'} records no run identity; start another --out")
    difference = _difference(info["identity"], identity)
    if difference is not None:
        raise ValueError(f"--resume: {out_dir} holds another run ({difference}); choose another --out")
    cases = {c["name"]: c for c in identity["cases"]}
    for rec in read_episodes(out_dir / "episodes.jsonl"):
        case = cases.get(rec.get("case"))
        if case is None or rec.get("seed") not in identity["seeds"] \
                or rec.get("env_kwargs") != case["env_kwargs"] or rec.get("controller_kwargs") != case["controller_kwargs"]:
            raise ValueError(f"--resume: {out_dir / 'episodes.jsonl'} holds an episode of another run "
                             f"(case {rec.get('case')!r}, seed {rec.get('seed')!r}); choose another --out")
