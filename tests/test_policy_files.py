"""Loading a policy directory runs no code from it (baselines/policy_files.py): crafted pickles
in the statistics and in the model's serialized entries stay inert, and each payload is
shown to be live by loading it the way that unpickles."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from baselines.learned import LearnedPolicy, algorithm_class
from baselines.policy_files import load_replay_buffer, save_replay_buffer

SHIPPED = Path(__file__).resolve().parents[1] / "eval" / "policies" / "friction-lc-residual"


class _Payload:
    """Unpickling it creates the file ``marker``: the stand-in for any code a pickle runs."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


def _copy(tmp_path: Path) -> Path:
    directory = tmp_path / "policy"
    shutil.copytree(SHIPPED, directory)
    return directory


def test_the_shipped_policy_loads_and_acts(tmp_path):
    policy = LearnedPolicy(_copy(tmp_path))
    action = policy.act(np.zeros(policy.observation_space.shape))
    assert action.shape == (1,) and np.isfinite(action).all()


def test_a_pickled_normalization_is_refused_and_never_loaded(tmp_path):
    directory = _copy(tmp_path)
    marker = tmp_path / "ran"
    (directory / "vecnormalize.npz").unlink()
    (directory / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(ValueError, match="vecnormalize.pkl is a pickle, which runs code"):
        LearnedPolicy(directory)
    assert not marker.exists()
    pickle.loads((directory / "vecnormalize.pkl").read_bytes())  # the payload is live
    assert marker.exists()


def test_statistics_with_object_arrays_are_refused(tmp_path):
    directory = _copy(tmp_path)
    np.savez(directory / "vecnormalize.npz", obs_mean=np.array([_Payload(tmp_path / "ran")], dtype=object))
    with pytest.raises(ValueError, match="not the observation statistics lc-train writes"):
        LearnedPolicy(directory)
    assert not (tmp_path / "ran").exists()


def test_a_model_with_crafted_serialized_entries_runs_nothing(tmp_path):
    """The payload replaces a serialized entry SB3 needs (the observation space) and comes as
    a new entry of its own; LearnedPolicy loads the model with neither run, and acts as the
    original does. SB3's own load of the same file runs it."""
    directory = _copy(tmp_path)
    marker = tmp_path / "ran"
    evil = {":type:": "<class 'object'>",
            ":serialized:": base64.b64encode(pickle.dumps(_Payload(marker))).decode()}
    path = directory / "model.zip"
    with zipfile.ZipFile(SHIPPED / "model.zip") as original, zipfile.ZipFile(path, "w") as crafted:
        for item in original.infolist():
            content = original.read(item.filename)
            if item.filename == "data":
                data = json.loads(content)
                data["observation_space"] = evil
                data["extra"] = evil
                content = json.dumps(data).encode()
            crafted.writestr(item, content)
    policy = LearnedPolicy(directory)
    assert not marker.exists()
    obs = np.linspace(-1.0, 1.0, policy.observation_space.shape[0])
    np.testing.assert_array_equal(policy.act(obs), LearnedPolicy(_copy(tmp_path / "clean")).act(obs))
    with pytest.raises(Exception):  # noqa: B017 (whatever SB3 makes of the payload's result)
        algorithm_class("td3").load(path, device="cpu")
    assert marker.exists()


def test_a_replay_buffer_is_saved_at_the_size_it_holds_and_restored(tmp_path):
    from gymnasium import spaces
    from stable_baselines3.common.buffers import ReplayBuffer

    box = spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
    buffer = ReplayBuffer(1000, box, box)
    rng = np.random.default_rng(0)
    for _ in range(7):
        o, a = rng.normal(size=(1, 3)), rng.normal(size=(1, 3))
        buffer.add(o, o + 1, a, np.array([1.0]), np.array([False]), [{}])
    path = tmp_path / "buffer.npz"
    save_replay_buffer(buffer, path)
    with np.load(path) as stored:
        assert stored["observations"].shape == (7, 1, 3)
    restored = ReplayBuffer(1000, box, box)
    load_replay_buffer(restored, path)
    assert restored.pos == 7 and not restored.full
    for key in ("observations", "next_observations", "actions", "rewards", "dones"):
        np.testing.assert_array_equal(getattr(restored, key)[:7], getattr(buffer, key)[:7])
