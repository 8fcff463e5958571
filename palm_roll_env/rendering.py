"""Offscreen pictures of the scene: colour and depth frames from a camera of the model.

:class:`OffscreenRenderer` draws the scene of a :class:`mujoco.MjData` into an offscreen
framebuffer and reads back an RGB image, a depth image in metres, or both from one pass. It
makes its own OpenGL context, chosen by :func:`gl_backend` when the renderer is created, not
when ``mujoco`` was imported: ``import mujoco`` reads ``MUJOCO_GL`` once and, without it, picks
GLFW, which needs a display; a renderer made through ``mujoco.Renderer`` after that fails
headless with ``mujoco.FatalError: an OpenGL platform library has not been loaded`` even if
``MUJOCO_GL=egl`` is set later. Here EGL is used whenever there is no display and
``MUJOCO_GL`` is unset or ``egl``, whatever was imported first.

:func:`camera_index` resolves the ``camera_name`` / ``camera_id`` arguments of the environments
(Gymnasium's ``MujocoEnv`` conventions) to a camera index of the model.
"""

from __future__ import annotations

import os
from typing import Any, Final

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FREE_CAMERA",
    "RENDER_MODES",
    "OffscreenRenderer",
    "camera_index",
    "camera_names",
    "gl_backend",
    "has_display",
]

#: The render modes of the environments, as Gymnasium's MuJoCo environments name them.
RENDER_MODES: Final[tuple[str, ...]] = ("human", "rgb_array", "depth_array", "rgbd_tuple")
#: ``camera_id`` of MuJoCo's free camera (the model's default view), as in ``MujocoEnv``.
FREE_CAMERA: Final[int] = -1
#: Backends this module can make a context for, by ``MUJOCO_GL`` value.
_BACKENDS: Final[tuple[str, ...]] = ("egl", "osmesa", "glfw")


def has_display() -> bool:
    """Whether an X11 or Wayland display is set (a window, and GLFW, can be opened)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def gl_backend() -> str:
    """The OpenGL backend a renderer made now uses: ``MUJOCO_GL`` if set, else EGL headless
    and GLFW with a display.

    Raises:
        RuntimeError: ``MUJOCO_GL`` names a backend other than egl, osmesa or glfw.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if not chosen:
        return "glfw" if has_display() else "egl"
    if chosen not in _BACKENDS:
        raise RuntimeError(
            f"MUJOCO_GL={chosen!r} is not a backend palm-roll-env can render with; "
            f"set MUJOCO_GL to one of {_BACKENDS} (egl without a display)"
        )
    return chosen


def _new_context(backend: str, width: int, height: int) -> Any:
    """An OpenGL context of ``backend`` (its module is imported only now)."""
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    return GLContext(width, height)


def camera_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """The model's camera names, in index order."""
    return tuple(
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"<camera {i}>"
        for i in range(model.ncam)
    )


def camera_index(
    model: mujoco.MjModel, camera_name: str | None, camera_id: int | None, default: str
) -> int:
    """The index of the camera named by ``camera_name`` or numbered ``camera_id`` (at most one
    of the two; neither: the camera named ``default``); :data:`FREE_CAMERA` (-1) for the free
    camera.

    Raises:
        ValueError: both are given, the name is not a camera of the model, or the number is
            out of range; the message lists the valid cameras.
    """
    names = camera_names(model)
    listing = ", ".join(f"{i}: {name!r}" for i, name in enumerate(names))
    if camera_name is not None and camera_id is not None:
        raise ValueError(
            f"camera_name={camera_name!r} and camera_id={camera_id!r} were both given; give at "
            "most one of them"
        )
    if camera_id is not None:
        if (
            isinstance(camera_id, bool)
            or not isinstance(camera_id, (int, np.integer))
            or not FREE_CAMERA <= camera_id < len(names)
        ):
            raise ValueError(
                f"camera_id={camera_id!r} is not allowed; give -1 (the free camera) or the "
                f"index of a camera of the scene ({listing})"
            )
        return int(camera_id)
    name = default if camera_name is None else camera_name
    if name not in names:
        raise ValueError(
            f"camera_name={name!r} is not a camera of the scene; choose one of {names}"
        )
    return names.index(name)


class OffscreenRenderer:
    """Draws a model's scene offscreen and reads back colour and depth.

    Args:
        model: The model; its offscreen framebuffer (``model.vis.global_.offwidth`` and
            ``offheight``) is grown to ``width`` x ``height`` if it is smaller.
        width, height: Image size (px).
        max_geom: Most geoms one scene holds.

    Raises:
        RuntimeError: no OpenGL context could be made; the message says what to set.
    """

    def __init__(
        self, model: mujoco.MjModel, width: int, height: int, max_geom: int = 10000
    ) -> None:
        self.width, self.height = int(width), int(height)
        self._model = model
        self.backend = gl_backend()
        vis = model.vis.global_
        vis.offwidth = max(vis.offwidth, self.width)
        vis.offheight = max(vis.offheight, self.height)
        self._context: Any = None
        self._mjr: mujoco.MjrContext | None = None
        try:
            self._context = _new_context(self.backend, self.width, self.height)
            self._context.make_current()
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        except (mujoco.FatalError, ImportError, AttributeError, OSError, RuntimeError) as error:
            self.close()
            hint = (
                "set MUJOCO_GL=egl (rendering without a display needs EGL)"
                if not has_display()
                else "check the display, or set MUJOCO_GL=egl to render offscreen"
            )
            raise RuntimeError(
                f"could not create an OpenGL context through MUJOCO_GL={self.backend!r}: "
                f"{error}; {hint}"
            ) from error
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        # Reversed depth (1 near, 0 far): precise far from the camera too.
        self._mjr.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)

    def render(
        self, data: mujoco.MjData, camera: int, *, rgb: bool = True, depth: bool = False
    ) -> tuple[NDArray[np.uint8] | None, NDArray[np.float32] | None]:
        """The (RGB, depth) images of ``data`` seen by camera index ``camera`` (-1: free).

        RGB is (height, width, 3) uint8; depth is (height, width) float32, the distance (m)
        from the camera plane along the view axis (the far clipping distance where no geometry
        is seen). Either is None when not asked for. Both are new arrays, top row first. The
        depth comes from a drawing of its own (see below), so asking for both draws twice.
        """
        if self._mjr is None:
            raise RuntimeError("render() was called after close()")
        cam = self._camera
        if camera == FREE_CAMERA:
            mujoco.mjv_defaultFreeCamera(self._model, cam)
        else:
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = int(camera)
        mujoco.mjv_updateScene(
            self._model,
            data,
            self._option,
            None,
            cam,
            mujoco.mjtCatBit.mjCAT_ALL,
            self._scene,
        )
        self._context.make_current()
        colour = buffer = None
        if rgb:
            mujoco.mjr_render(self._rect, self._scene, self._mjr)
            colour = np.empty((self.height, self.width, 3), dtype=np.uint8)
            mujoco.mjr_readPixels(colour, None, self._rect, self._mjr)
            colour = np.ascontiguousarray(colour[::-1])  # OpenGL's rows start at the bottom
        if depth:
            # A second drawing in segmentation colours: without the floor's reflection, the
            # shadows and the skybox, whose passes overwrite the depth buffer.
            flags = self._scene.flags
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
            try:
                mujoco.mjr_render(self._rect, self._scene, self._mjr)
            finally:
                flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
            buffer = np.empty((self.height, self.width), dtype=np.float32)
            mujoco.mjr_readPixels(None, buffer, self._rect, self._mjr)
        return colour, None if buffer is None else self._metres(buffer[::-1])

    def _metres(self, reversed_depth: NDArray[np.float32]) -> NDArray[np.float32]:
        """Depth-buffer values (reversed: 1 at the near plane, 0 at the far one) to metres.

        The perspective projection stores d = n (f - z) / (z (f - n)) for a point at distance
        z, with n, f the near and far clipping distances; so z = f n / (n + d (f - n)).
        """
        extent = self._model.stat.extent
        near = float(self._model.vis.map.znear * extent)
        far = float(self._model.vis.map.zfar * extent)
        d = reversed_depth.astype(np.float64)
        if self._scene.camera[0].orthographic:
            z = far - d * (far - near)
        else:
            z = far * near / (near + d * (far - near))
        return np.ascontiguousarray(z, dtype=np.float32)

    def close(self) -> None:
        """Free the OpenGL resources (the renderer cannot render afterwards)."""
        if self._mjr is not None:
            if self._context is not None:
                self._context.make_current()
            self._mjr.free()
            self._mjr = None
        if self._context is not None:
            self._context.free()
            self._context = None

    def __del__(self) -> None:
        # At interpreter shutdown modules (contextlib, the GL library) may be gone already.
        try:  # noqa: SIM105
            self.close()
        except Exception:
            pass
