"""Rendering decoupled from control: frames paced in simulated time, and the MJCF's cameras.

``"human"`` and ``"rgb_array_list"`` take frames at :data:`RENDER_FPS` per simulated second
whatever the control period, so that ``gym.make(id, render_mode="rgb_array_list")`` under
``RecordVideo`` writes a real-time video; ``"rgb_array"`` and ``"depth_array"`` render one
frame per ``render()`` call.
"""

from __future__ import annotations

import functools
import warnings
from xml.etree import ElementTree

__all__ = ["DEFAULT_CAMERA", "PACED_MODES", "RENDER_FPS", "FramePacer", "camera_names", "resolve_camera"]

#: frames per simulated second of the "human" and "rgb_array_list" render modes
RENDER_FPS = 50
PACED_MODES = ("human", "rgb_array_list")
#: the camera a plant renders from by default, where its MJCF file has one of that name
DEFAULT_CAMERA = "side"

# RecordVideo asks for a frame after every step; an "rgb_array_list" env answers with the
# frames due since the last call, usually none, which Gymnasium reports as a lost frame
warnings.filterwarnings("ignore", message=r".*Trying to capture render frame but 'env.render\(\)' has just been called")


class FramePacer:
    """When a paced render mode takes its next frame: one per 1/RENDER_FPS of simulated time."""

    def __init__(self, render_mode: str | None):
        self.paced = render_mode in PACED_MODES
        self._next = 0.0

    def reset(self) -> None:
        self._next = 0.0

    def due(self, t: float) -> bool:
        """True (and the next frame scheduled) if a frame is due at simulated time t [s]."""
        if not self.paced or t < self._next - 1e-9:
            return False
        self._next += 1.0 / RENDER_FPS
        return True


@functools.cache
def camera_names(xml_path: str) -> tuple[str, ...]:
    """The named cameras of an MJCF file."""
    return tuple(c.get("name") for c in ElementTree.parse(xml_path).iter("camera") if c.get("name"))


def resolve_camera(camera_name: str | None, cameras: tuple[str, ...]) -> str | None:
    """The camera to render from: ``camera_name`` if the plant has it (``cameras``), None
    (the free camera) for :data:`DEFAULT_CAMERA` on a plant without it.

    Raises:
        ValueError: for another name the plant lacks.
    """
    if camera_name is None or camera_name in cameras:
        return camera_name
    if camera_name == DEFAULT_CAMERA:
        return None
    raise ValueError(f"camera_name must be one of {cameras} or None (the free camera), got {camera_name!r}")
