"""Videos of evaluated cases: one real-time mp4 per case (``lc-eval --video``), and single frames.

The episode is run again with ``render_mode="rgb_array_list"``, whose frames the plants take
at ``RENDER_FPS`` per simulated second whatever the control period, under Gymnasium's
``RecordVideo`` (which needs MoviePy, part of the ``eval`` extra).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import mujoco
import numpy as np
from gymnasium.wrappers import RecordVideo

from eval.plots import slug
from eval.scenarios import Case
from eval.trajectory import rollout
from lc_envs.registration import make_env

#: size [pixels] of a figure's frame
FRAME_SIZE = 360

__all__ = ["record_video", "render_configuration"]


def record_video(case: Case, seed: int, directory: Path, camera_name: str = "side") -> Path:
    """Run one episode of ``case`` from ``seed`` and write ``directory/<case>.mp4``.

    Raises:
        ValueError: without MoviePy.
    """
    try:
        import moviepy  # noqa: F401  (RecordVideo imports it only when it writes)
    except ImportError:
        raise ValueError("videos need MoviePy: pip install 'lc-envs[eval]'") from None
    from eval.runner import make_policy

    if case.env_kwargs.get("render_mode") not in (None, "rgb_array_list"):
        raise ValueError(f"case {case.name!r}: a video renders its episode itself (render_mode 'rgb_array_list'); "
                         f"drop render_mode={case.env_kwargs['render_mode']!r} from its keywords")
    directory.mkdir(parents=True, exist_ok=True)
    name = slug(case.name)
    kwargs = {"camera_name": camera_name, **case.env_kwargs, "render_mode": "rgb_array_list"}
    env = make_env(case.env_id, **kwargs)
    with warnings.catch_warnings():
        # each case writes its own file into the one folder: nothing is overwritten
        warnings.filterwarnings("ignore", message=".*Overwriting existing videos.*")
        env = RecordVideo(env, str(directory), episode_trigger=lambda _: True, name_prefix=name)
    try:
        rollout(env, make_policy(case, env), seed)
    finally:
        env.close()  # writes the file
    path = directory / f"{name}.mp4"
    (directory / f"{name}-episode-0.mp4").replace(path)
    return path


def render_configuration(case: Case, q: np.ndarray, camera_name: str = "side") -> np.ndarray | None:
    """A frame of ``case``'s plant with its link joints at q [rad] (None where offscreen
    rendering is not available: the figure is drawn without it)."""
    kwargs = {**case.env_kwargs, "render_mode": "rgb_array", "camera_name": camera_name, "width": FRAME_SIZE,
              "height": FRAME_SIZE}
    env = make_env(case.env_id, **kwargs)
    try:
        env.reset(seed=0)
        plant = env.unwrapped
        plant.data.qpos[plant.link_qpos] = q
        mujoco.mj_forward(plant.model, plant.data)
        return env.render()
    except Exception as err:  # noqa: BLE001  (no GL context on this machine: EGL, OSMesa or a display)
        warnings.warn(f"case {case.name!r}: no frame of the arm ({type(err).__name__}: {err})", stacklevel=2)
        return None
    finally:
        env.close()
