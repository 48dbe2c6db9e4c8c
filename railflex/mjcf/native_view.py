"""A native model (:mod:`railflex.mjcf.native`) in MuJoCo's own viewer and renderer.

Both step the model with plain ``mujoco.mj_step`` while the railflex passive callback is
installed, so what is shown is railflex's dynamics (flexible car body, suspension, contact,
controller) -- in this process: the callback and the model's context live in the Python
process that built the :class:`~railflex.mjcf.native.NativeModel`. For another process
(``python -m mujoco.viewer``, ``simulate``), export the model with its engine plugin
(:mod:`railflex.mjcf.plugin_export`, ``railflex export NAME --format mjcf``) and load the plugin
library there first.

- :func:`view`: the interactive passive viewer (needs a display; without one a clear error).
- :func:`render_gif`: offscreen frames (``mujoco.Renderer``; headless with ``MUJOCO_GL=egl``
  set before Python starts) written as an animated GIF (Pillow).

Public names: :func:`view`, :func:`render_gif`, :func:`has_display`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import mujoco
import numpy as np

from railflex.errors import InputError
from railflex.mjcf.native import NativeModel, passive_callback

__all__ = ["view", "render_gif", "has_display"]


def has_display() -> bool:
    """An X11 or Wayland display is available to open a window."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(nm: NativeModel, *, duration: float | None = None, realtime: bool = True) -> None:
    """Open MuJoCo's passive viewer on ``nm`` and step it (railflex forces in ``mj_step``)
    until the window closes or ``duration`` s (default: the tabulated inputs) have passed."""
    if not has_display():
        raise InputError("view: no display (DISPLAY/WAYLAND_DISPLAY unset); use render_gif with MUJOCO_GL=egl")
    import mujoco.viewer

    data = nm.new_data()
    t_end = nm.n_steps * nm.dt if duration is None else float(duration)
    with passive_callback(), mujoco.viewer.launch_passive(nm.model, data) as handle:
        wall0 = time.perf_counter()
        while handle.is_running() and data.time < t_end:
            mujoco.mj_step(nm.model, data)
            handle.sync()
            if realtime:
                lag = data.time - (time.perf_counter() - wall0)
                if lag > 0:
                    time.sleep(lag)


def render_gif(nm: NativeModel, path, *, duration: float, fps: float = 25.0, width: int = 480, height: int = 270,
               camera: str | int = -1) -> Path:
    """Step ``nm`` for ``duration`` s and write frames at ``fps`` to the GIF ``path``; returns it.

    Raises InputError when no offscreen OpenGL context can be made (set ``MUJOCO_GL=egl``)."""
    from PIL import Image

    if not duration > 0 or not fps > 0:
        raise InputError(f"render_gif: expected duration > 0 s and fps > 0, got {duration}, {fps}")
    try:
        renderer = mujoco.Renderer(nm.model, int(height), int(width))
    except Exception as exc:  # noqa: BLE001 - MuJoCo/OpenGL raise several kinds
        raise InputError(f"render_gif: no OpenGL context ({type(exc).__name__}: {exc}); "
                         "set MUJOCO_GL=egl before starting Python") from None
    data = nm.new_data()
    every = max(1, int(round(1.0 / (fps * nm.dt))))
    n = int(round(duration / nm.dt))
    frames = []
    with passive_callback():
        for k in range(n):
            if k % every == 0:
                renderer.update_scene(data, camera=camera)
                frames.append(Image.fromarray(np.asarray(renderer.render())))
            mujoco.mj_step(nm.model, data)
    renderer.close()
    out = Path(path)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 * every * nm.dt), loop=0)
    return out
