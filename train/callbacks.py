"""Callbacks of a training run: a progress bar, the periodic orbit-metric evaluation, and a clean
stop on SIGINT."""

from __future__ import annotations

import json
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm

from baselines.learned import SB3Policy
from baselines.policy_files import save_normalizer
from eval.metrics import episode_metrics
from eval.trajectory import rollout
from train.config import EVAL_SEED_OFFSET

__all__ = ["OrbitEvalCallback", "ProgressBar", "StopOnInterrupt", "score"]


def score(entry: dict[str, float], select: str) -> float:
    """An evaluation's score under ``select``, lower is better (the reward negated); NaN: +inf."""
    value = entry.get(select)
    if value is None or not np.isfinite(value):
        return np.inf
    return -float(value) if select == "mean_reward" else float(value)


class StopOnInterrupt(BaseCallback):
    """Ends ``learn()`` at the next environment step after SIGINT (Ctrl-C), instead of letting a
    KeyboardInterrupt land wherever the main thread is: inside a lock that TensorBoard's writer
    thread shares with it, such an interrupt has left the process hung at exit. ``interrupted``
    says whether it stopped the run; a second SIGINT interrupts at once (the previous handler
    is back after the first). Only where the callback runs on the main thread (signals go there)."""

    def __init__(self):
        super().__init__()
        self.interrupted = False
        self._previous = None

    def _on_training_start(self) -> None:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)

    def _handle(self, signum, frame) -> None:
        self.interrupted = True
        signal.signal(signal.SIGINT, self._previous)

    def _on_step(self) -> bool:
        return not self.interrupted

    def _on_training_end(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


class ProgressBar(BaseCallback):
    """A tqdm bar over the environment steps (SB3's own needs the ``rich`` package)."""

    def __init__(self, total: int, show: bool):
        super().__init__()
        self.bar = tqdm(total=total, unit="step", unit_scale=True, disable=not show, dynamic_ncols=True)

    def _on_step(self) -> bool:
        self.bar.update(self.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class OrbitEvalCallback(BaseCallback):
    """EvalCallback-style: every ``eval_freq`` steps, evaluate on the orbit metrics and keep the best model.

    The deterministic policy runs ``n_episodes`` episodes on seeds ``EVAL_SEED_OFFSET + k``
    in one evaluation environment (made once, so its reference orbits are computed once);
    the mean of ``select`` decides the best model (``best_model.zip``): the lowest orbit_error
    or energy_rmse, the highest mean_reward. Results are appended to ``evaluations.jsonl`` and
    written to TensorBoard (``eval/*``) at the step they ran.

    Args:
        make_env: builds the evaluation environment.
        out_dir: the run directory.
        eval_freq: environment steps between evaluations.
        n_episodes: episodes per evaluation.
        normalizer: the training's ``VecNormalize`` (its observation statistics), or None.
        best: the best score so far (:func:`score`; a resumed run continues from its record).
        select: the metric that decides (:data:`train.config.SELECT_BY`).
    """

    def __init__(self, make_env: Callable[[], gym.Env], out_dir: Path, eval_freq: int, n_episodes: int,
                 normalizer=None, best: float = np.inf, select: str = "orbit_error"):
        super().__init__()
        self.select = select
        self.make_env = make_env
        self.out_dir = out_dir
        self.eval_freq = eval_freq
        self.n_episodes = n_episodes
        self.normalizer = normalizer
        self.best = best
        self._env: gym.Env | None = None
        self._next = eval_freq
        self._last = -1
        self._start = time.perf_counter()

    def _init_callback(self) -> None:
        # a resumed run continues the evaluation schedule where it stopped: the model's own count
        # (the callback's num_timesteps is set only once training starts)
        self._next = (self.model.num_timesteps // self.eval_freq + 1) * self.eval_freq

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
            self.evaluate()
        return True

    def _on_training_end(self) -> None:
        if self._last != self.num_timesteps:  # the final model is always evaluated: a best model exists
            self.evaluate()
        if self._env is not None:
            self._env.close()

    def evaluate(self) -> dict[str, float]:
        """Run the evaluation episodes now; the entry written to ``evaluations.jsonl``."""
        self._last = self.num_timesteps
        if self._env is None:
            self._env = self.make_env()
        env = self._env
        policy = SB3Policy(self.model, self.normalizer)
        rows = []
        for k in range(self.n_episodes):
            traj = rollout(env, policy, EVAL_SEED_OFFSET + k)
            task = env.unwrapped.plant.task  # the episode's plant (a plant_randomization draws one per episode)
            m = episode_metrics(traj, {float(h): task.reference_orbit(h) for _, h in traj.schedule})
            rows.append((traj.total_reward, m["energy_rmse"], np.nan if m["orbit_error"] is None else m["orbit_error"]))
        reward, energy, orbit = (float(np.nanmean(c)) for c in zip(*rows, strict=True))
        entry = {"timesteps": int(self.num_timesteps), "mean_reward": reward, "energy_rmse": energy,
                 "orbit_error": orbit, "wall_seconds": time.perf_counter() - self._start}
        with (self.out_dir / "evaluations.jsonl").open("a") as f:
            f.write(json.dumps(entry) + "\n")
        for key in ("mean_reward", "energy_rmse", "orbit_error"):
            self.logger.record(f"eval/{key}", entry[key])
        self.logger.dump(self.num_timesteps)
        current = score(entry, self.select)
        if current < self.best:
            self.best = current
            self.model.save(self.out_dir / "best_model.zip")
            if self.normalizer is not None:  # the statistics the best model was evaluated with
                save_normalizer(self.normalizer, self.out_dir / "best_vecnormalize.npz")
        return entry
