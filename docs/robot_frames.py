"""The catalogue robots as the plant draws them: one frame of each at its task's equilibrium.

Each robot of the catalogue (the ``[robots]`` extra), on ``lc_envs/Arm-v0``, seen by the
``"side"`` camera after ``reset(seed=0)``: its meshes (the collision meshes where the visual
ones are Collada, lc_envs/robots/mjcf.py), its base, the floor under it.

    MUJOCO_GL=egl python docs/robot_frames.py     # writes docs/figures/robots/<robot>-frame.png
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import lc_envs  # noqa: E402, F401
from lc_envs.robots import CATALOGUE  # noqa: E402

#: the frame's side [pixels]
SIDE = 360


def main() -> list[Path]:
    out = Path(__file__).resolve().parent / "figures" / "robots"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for robot in CATALOGUE:
        env = gym.make("lc_envs/Arm-v0", robot=robot, render_mode="rgb_array", width=SIDE, height=SIDE)
        env.reset(seed=0)
        path = out / f"{robot}-frame.png"
        plt.imsave(path, env.render())
        env.close()
        paths.append(path)
    return paths


if __name__ == "__main__":
    for path in main():
        print(path)
