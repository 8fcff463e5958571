"""One episode of a controller to a video of the side camera, a palm-tilt plot and a summary.

::

    palm-roll-bench demo                                   # palm expert, PalmRoll-v0, cube 0 -> 2
    palm-roll-bench demo --controller ppo --out ppo.gif --seed 3
    palm-roll-bench demo --env-id GraspRoll-v0 --controller expert-grasp \
        --env-kwargs '{"prism": "cube", "mass": 1.0}' --out docs/grasp_roll_episode.gif

The default is the palm expert on PalmRoll-v0; ``--env-id`` and ``--controller`` choose
another pair (``expert-grasp`` is the full expert of GraspRoll-v0). The camera is the scene's
``side`` camera on PalmRoll-v0 and ``overview`` on GraspRoll-v0 (the side camera, at palm-up
height, does not see the table); ``--camera`` picks another. The video is a GIF (pillow) or, with
``imageio-ffmpeg`` installed, an MP4 -- chosen by the file suffix; one frame every
``--frame-every`` env steps (10 ms each), played in real time. The plot shows the palm tilt and
the resting face over time. The summary gives faces rolled, success, end reason and time, as
the evaluation row (:func:`benchmarks.evaluate.run_episode`) has them.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.arguments import json_object

__all__ = ["DemoResult", "add_parser", "plot_tilt", "run", "run_demo", "write_video"]

DEFAULT_KWARGS: dict[str, Any] = {"prism": "cube", "initial_face": 0, "target_face": 2}
#: The camera of each environment's video when none is given (others: ``side``).
DEFAULT_CAMERA: dict[str, str] = {"GraspRoll-v0": "overview"}


@dataclass
class DemoResult:
    """What the demo episode did and where its files went.

    Attributes:
        row: The evaluation row of the episode (:data:`benchmarks.evaluate.ROW_COLUMNS`).
        times: Simulated time of each recorded step (s), reset included.
        tilts: Palm tilt at those times (rad).
        faces: Resting face at those times.
        video: Path of the video, or None.
        plot: Path of the tilt plot, or None.
    """

    row: dict[str, Any]
    times: list[float] = field(default_factory=list)
    tilts: list[float] = field(default_factory=list)
    faces: list[int] = field(default_factory=list)
    video: Path | None = None
    plot: Path | None = None

    def summary(self) -> str:
        """A few lines for the terminal."""
        row = self.row
        end = float(self.times[-1]) if self.times else float("nan")
        lines = [
            f"{row['controller']} on {row['env_id']} ({row['prism']}, face "
            f"{row['initial_face']} -> {row['target_face']}), seed {row['seed']}:",
            f"  faces rolled: {row['faces_rolled']} of {row['faces']} "
            f"(final face {row['final_face']})",
            f"  success: {'yes' if row['success'] else 'no'} ({row['end_reason']})",
            f"  time: {end:.2f} s simulated, {row['steps']} steps, "
            f"{row['wall_seconds']:.1f} s wall",
        ]
        if row["time_to_success"] is not None:
            lines.insert(3, f"  time to success: {row['time_to_success']:.2f} s")
        if self.video is not None:
            lines.append(f"  video: {self.video}")
        if self.plot is not None:
            lines.append(f"  tilt plot: {self.plot}")
        return "\n".join(lines)


def write_video(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: float) -> Path:
    """Write ``frames`` (RGB uint8) to ``path``: MP4 via imageio-ffmpeg, anything else as GIF.

    Raises:
        ValueError: an ``.mp4`` is asked for but imageio-ffmpeg is not installed.
    """
    import imageio.v3 as iio

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() in (".mp4", ".m4v", ".mov"):
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ValueError(
                f"{out.name}: MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                "give a .gif path instead"
            ) from None
        iio.imwrite(out, np.stack(frames), fps=fps, codec="libx264")
    else:
        # GIF frame durations are in milliseconds (pillow plugin); loop forever.
        iio.imwrite(out, np.stack(frames), duration=1000.0 / fps, loop=0)
    return out


def plot_tilt(
    times: Sequence[float],
    tilts: Sequence[float],
    faces: Sequence[int],
    path: str | os.PathLike[str],
    title: str = "",
) -> Path:
    """Plot the palm tilt (deg) and the resting face over time to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(times, np.degrees(tilts), color="C0", label="palm tilt")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("palm tilt (deg)", color="C0")
    twin = ax.twinx()
    twin.step(times, faces, where="post", color="C1", label="resting face")
    twin.set_ylabel("resting face", color="C1")
    twin.yaxis.set_major_locator(MaxNLocator(integer=True))
    if title:
        ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def run_demo(
    controller: str = "expert",
    env_id: str = "PalmRoll-v0",
    env_kwargs: Mapping[str, Any] | None = None,
    seed: int = 0,
    video: str | os.PathLike[str] | None = "palm_roll_episode.gif",
    plot: str | os.PathLike[str] | None = "palm_roll_tilt.png",
    *,
    width: int = 320,
    height: int = 240,
    frame_every: int = 4,
    max_episode_steps: int | None = None,
    camera: str | None = None,
) -> DemoResult:
    """Play one episode of ``controller`` and write its video and tilt plot.

    Args:
        controller: A name of :data:`benchmarks.grid.CONTROLLERS`.
        env_id: Gymnasium id.
        env_kwargs: ``gymnasium.make`` keywords; default cube, face 0 -> 2.
        seed: Reset seed.
        video: Video path (``.gif``, or ``.mp4`` with imageio-ffmpeg); None records none.
        plot: Tilt plot PNG path; None draws none.
        width, height: Frame size (px).
        frame_every: Keep one frame every this many env steps.
        max_episode_steps: Override of the registered time limit.
        camera: Scene camera of the video; None takes :data:`DEFAULT_CAMERA`'s (or ``side``).
    """
    os.environ.setdefault("MUJOCO_GL", "egl" if not os.environ.get("DISPLAY") else "glfw")
    import gymnasium as gym

    import palm_roll_env  # noqa: F401  (registers the environments)
    from benchmarks.evaluate import run_episode
    from benchmarks.grid import Cell, check_controller

    if frame_every < 1:
        raise ValueError(f"frame_every={frame_every!r} must be >= 1")
    check_controller(controller)
    kwargs = dict(DEFAULT_KWARGS if env_kwargs is None else env_kwargs)
    cell = Cell.make(controller, env_id, max_episode_steps=max_episode_steps, **kwargs)
    render = {} if video is None else {"render_mode": "rgb_array", "width": width, "height": height}
    view = DEFAULT_CAMERA.get(env_id, "side") if camera is None else camera
    make_kwargs = {"camera": view, **cell.kwargs, **render}
    env = gym.make(env_id, max_episode_steps=max_episode_steps, **make_kwargs)
    result = DemoResult(row={})
    frames: list[np.ndarray] = []

    def on_step(info: dict[str, Any]) -> None:
        if video is not None and len(result.times) % frame_every == 0:
            frames.append(np.asarray(env.render()))
        result.times.append(float(info["time"]))
        result.tilts.append(float(info["palm_tilt"]))
        result.faces.append(int(info["resting_face"]))

    try:
        result.row = run_episode(cell, seed, env=env, on_step=on_step)
    finally:
        env.close()
    title = f"{controller} on {env_id}, seed {seed}"
    if video is not None and frames:
        dt = (result.times[-1] - result.times[0]) / max(len(result.times) - 1, 1)
        result.video = write_video(frames, video, fps=1.0 / (dt * frame_every))
    if plot is not None:
        result.plot = plot_tilt(result.times, result.tilts, result.faces, plot, title)
    return result


# --- command line ---------------------------------------------------------------------------


def add_parser(subparsers: Any) -> None:
    """Add the ``demo`` subcommand to an argparse ``subparsers`` object."""
    from benchmarks.grid import controller_names

    parser = subparsers.add_parser(
        "demo",
        help="one episode to a video and a palm-tilt plot, with a summary",
        description="Play one episode (default: the palm expert on PalmRoll-v0) and write a "
        "video of the side camera and a palm-tilt plot.",
    )
    parser.add_argument(
        "--controller",
        default="expert",
        metavar="NAME",
        help=f"the controller played: {', '.join(controller_names())} (default expert)",
    )
    parser.add_argument(
        "--env-id", default="PalmRoll-v0", help="PalmRoll-v0 or GraspRoll-v0 (PalmRoll-v0)"
    )
    parser.add_argument(
        "--env-kwargs",
        type=json_object,
        default=dict(DEFAULT_KWARGS),
        help="gymnasium.make keywords as JSON (default: cube, face 0 -> 2)",
    )
    parser.add_argument("--seed", type=int, default=0, help="reset seed (0)")
    parser.add_argument("--out", default="palm_roll_episode.gif", help=".gif, or .mp4 (ffmpeg)")
    parser.add_argument("--plot", default="palm_roll_tilt.png", help="tilt plot PNG")
    parser.add_argument("--width", type=int, default=320, help="frame width in pixels (320)")
    parser.add_argument("--height", type=int, default=240, help="frame height in pixels (240)")
    parser.add_argument("--frame-every", type=int, default=4, help="env steps per video frame")
    parser.add_argument(
        "--camera", default=None, help="scene camera (default: side; overview on GraspRoll-v0)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the ``demo`` subcommand; exit status (0 on success of the episode, 1 otherwise)."""
    import gymnasium as gym

    try:
        result = run_demo(
            args.controller,
            args.env_id,
            args.env_kwargs,
            args.seed,
            args.out,
            args.plot,
            width=args.width,
            height=args.height,
            frame_every=args.frame_every,
            camera=args.camera,
        )
    except (ValueError, gym.error.Error) as exc:
        print(f"palm-roll-bench demo: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    return 0 if result.row["success"] else 1


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.demo ...`` (the ``demo`` subcommand alone)."""
    parser = argparse.ArgumentParser(prog="palm-roll-bench")
    subparsers = parser.add_subparsers(dest="command", required=True)
    add_parser(subparsers)
    args = parser.parse_args(["demo", *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
