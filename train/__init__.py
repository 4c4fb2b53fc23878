"""Training residual (or from-scratch) policies with Stable-Baselines3: ``lc-train``.

The top layer of lc-envs: it builds on the residual environments (:mod:`baselines.residual`)
and evaluates during training with the harness's rollout and orbit metrics (:mod:`eval`).

- :mod:`train.config`: :class:`~train.config.TrainConfig`, everything a run is made of;
- :mod:`train.callbacks`: the progress bar and the orbit-metric evaluation;
- :mod:`train.run`: :func:`~train.run.train`, which writes the run directory;
- :mod:`train.cli`: the ``lc-train`` command.
"""

from train.config import DEFAULT_HYPERPARAMS, EVAL_SEED_OFFSET, TrainConfig
from train.run import train

__all__ = ["DEFAULT_HYPERPARAMS", "EVAL_SEED_OFFSET", "TrainConfig", "train"]
