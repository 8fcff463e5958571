"""One episode of a controller to a video, a palm-tilt plot and a summary.

::

    palm-roll-bench demo                                   # palm expert, PalmRoll-v0, cube 0 -> 2
    palm-roll-bench demo --controller ppo --out ppo.gif --seed 3
    palm-roll-bench demo --env-id GraspRoll-v0 --controller expert-grasp \
        --env-kwargs '{"prism": "cube", "target_face": 3, "mass": 0.1}' --out episode.mp4

The default is the palm expert on PalmRoll-v0; ``--env-id`` and ``--controller`` choose
another pair (``expert-grasp`` is the full expert of GraspRoll-v0). The files are named after
the environment unless given: ``palm_roll_episode.gif`` and ``palm_roll_tilt.png`` on
PalmRoll-v0, ``grasp_roll_episode.gif`` and ``grasp_roll_tilt.png`` on GraspRoll-v0. The camera
is the scene's ``follow`` camera, which rides with the hand (on GraspRoll-v0 it keeps the grasp,
the turn palm-up, the drop and the roll in view); ``--camera`` picks another (``side``,
``overview``). The video is a GIF (pillow) or, when the name ends in ``.mp4``, an MP4 through
imageio-ffmpeg (``pip install 'palm-roll-env[video]'``); one frame every ``--frame-every`` env
steps (10 ms each), played in real time. The plot shows the palm tilt and the resting face over
time. A progress line is printed (to stderr) every simulated second. The summary gives success,
end reason and time as the evaluation row (:func:`benchmarks.evaluate.run_episode`) has them;
on PalmRoll-v0 the faces rolled, on GraspRoll-v0 the task's phases instead: when the object left
the table, when and on which face it came to rest on the palm, and the faces it rolled there.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from benchmarks.arguments import json_object, run_alone
from palm_roll_env.constants import CAMERAS

__all__ = [
    "DEFAULT_CAMERA",
    "DemoResult",
    "add_parser",
    "default_files",
    "plot_tilt",
    "run",
    "run_demo",
    "write_phases",
    "write_video",
]

DEFAULT_KWARGS: dict[str, Any] = {"prism": "cube", "initial_face": 0, "target_face": 2}
#: The camera of the video when none is given: the one that rides with the hand.
DEFAULT_CAMERA = "follow"
#: Video suffixes written as MP4 (through imageio-ffmpeg); any other is a GIF.
MP4_SUFFIXES = (".mp4", ".m4v", ".mov")
#: The object counts as lifted off the table once its centre is this much (m) above its start.
LIFT_HEIGHT = 0.005
#: Seconds of simulated time between progress lines.
PROGRESS_EVERY = 1.0


def default_files(env_id: str) -> tuple[str, str]:
    """The video and plot names used when none are given: ``grasp_roll_episode.gif`` and
    ``grasp_roll_tilt.png`` for GraspRoll-v0, ``palm_roll_...`` otherwise."""
    stem = "grasp_roll" if env_id.split(":")[-1].startswith("GraspRoll") else "palm_roll"
    return f"{stem}_episode.gif", f"{stem}_tilt.png"


def _check_video_writer(path: str | os.PathLike[str]) -> None:
    """Raise at once (before the episode) when an MP4 is asked for and cannot be written."""
    if Path(path).suffix.lower() in MP4_SUFFIXES:
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ValueError(
                f"{Path(path).name}: MP4 needs imageio-ffmpeg; install the video extra "
                "(pip install 'palm-roll-env[video]') or give a .gif path"
            ) from None


@dataclass
class DemoResult:
    """What the demo episode did and where its files went.

    Attributes:
        row: The evaluation row of the episode (:data:`benchmarks.results.ROW_COLUMNS`).
        times: Simulated time of each recorded step (s), reset included.
        tilts: Palm tilt at those times (rad).
        faces: Resting face at those times.
        video: Path of the video, or None.
        plot: Path of the tilt plot, or None.
        on_hand: Whether the object rested on the hand, at those times.
        heights: Height (m, world z) of the object's centre, at those times.
        touching: Whether the object touched the hand, at those times.
        frames: Video frames written.
        n_faces: Resting faces of the simulated object.
        phases: Path of the phase pictures, or None.
    """

    row: dict[str, Any]
    times: list[float] = field(default_factory=list)
    tilts: list[float] = field(default_factory=list)
    faces: list[int] = field(default_factory=list)
    video: Path | None = None
    plot: Path | None = None
    on_hand: list[bool] = field(default_factory=list)
    heights: list[float] = field(default_factory=list)
    touching: list[bool] = field(default_factory=list)
    frames: int = 0
    n_faces: int = 0
    phases: Path | None = None

    @property
    def lifted_index(self) -> int | None:
        """Index (into ``times``) of the first reading with the object :data:`LIFT_HEIGHT`
        above its start, or None."""
        if not self.heights:
            return None
        start = self.heights[0]
        return next((i for i, z in enumerate(self.heights) if z > start + LIFT_HEIGHT), None)

    @property
    def lifted_at(self) -> float | None:
        """Time (s) the object first rose :data:`LIFT_HEIGHT` above its start, or None."""
        index = self.lifted_index
        return None if index is None else self.times[index]

    @property
    def landed_at(self) -> int | None:
        """Index (into ``times``) of the first reading with the object resting on the hand."""
        return next((i for i, on in enumerate(self.on_hand) if on), None)

    def palm_rolls(self) -> int:
        """Signed faces rolled on the palm after the object first rested on it (changes of the
        resting face while the object touches the hand; not those of a falling object)."""
        start = self.landed_at
        n = self.n_faces
        if start is None or n < 2:
            return 0
        rolled = 0
        for i in range(start + 1, len(self.faces)):
            if self.touching[i]:
                delta = (self.faces[i] - self.faces[i - 1]) % n
                rolled += delta - n if delta > n // 2 else delta
        return rolled

    def summary(self) -> str:
        """A few lines for the terminal."""
        row = self.row
        end = float(self.times[-1]) if self.times else float("nan")
        # GraspRoll-v0 has no initial face (the grasp decides the face that lands).
        faces = (
            f"face {row['target_face']}"
            if row["initial_face"] is None
            else f"face {row['initial_face']} -> {row['target_face']}"
        )
        lines = [
            f"{row['controller']} on {row['env_id']} ({row['prism']}, {faces}), "
            f"seed {row['seed']}:",
            *self._progress_lines(),
            f"  success: {'yes' if row['success'] else 'no'} ({row['end_reason']})",
            f"  time: {end:.2f} s simulated, {row['steps']} steps, "
            f"{row['wall_seconds']:.1f} s wall",
        ]
        if row["time_to_success"] is not None:
            lines.insert(-1, f"  time to success: {row['time_to_success']:.2f} s")
        if self.video is not None:
            lines.append(f"  video: {self.video} ({self.frames} frames)")
        if self.plot is not None:
            lines.append(f"  tilt plot: {self.plot}")
        if self.phases is not None:
            lines.append(f"  phase pictures: {self.phases}")
        return "\n".join(lines)

    def phase_steps(self) -> list[tuple[str, int]]:
        """The moments a picture of the episode should show, as (label, index into ``times``).

        GraspRoll-v0: the grasp (the object lifted off the table), the turn palm-up (halfway
        from the lift to the landing), the drop (the object first resting on the palm), the
        roll (the largest palm tilt after the landing) and the end. PalmRoll-v0: the start,
        each change of the resting face, the end. Moments that did not happen are left out.
        """
        if not self.times:
            return []
        last = len(self.times) - 1
        end = (f"end: face {self.faces[last]}", last)
        if not str(self.row.get("env_id", "")).split(":")[-1].startswith("GraspRoll"):
            changes = [
                (f"rolled to face {self.faces[i]}", i)
                for i in range(1, last + 1)
                if self.faces[i] != self.faces[i - 1] and self.touching[i]
            ]
            return [(f"start: face {self.faces[0]}", 0), *changes, end]
        moments: list[tuple[str, int]] = []
        lift = self.lifted_index
        landed = self.landed_at
        if lift is not None:
            moments.append(("grasp", lift))
        if lift is not None and landed is not None and landed > lift:
            moments.append(("turn palm-up", (lift + landed) // 2))
        if landed is not None:
            moments.append((f"drop: face {self.faces[landed]}", landed))
            after = range(landed, last + 1)
            tilt = max(after, key=lambda i: abs(self.tilts[i]))
            if abs(self.tilts[tilt]) > 0.05 and tilt not in (landed, last):
                moments.append(("roll", tilt))
        return [*moments, end]

    def _progress_lines(self) -> list[str]:
        """What the object did: faces rolled (PalmRoll), or the grasp task's phases."""
        row = self.row
        if not str(row["env_id"]).split(":")[-1].startswith("GraspRoll"):
            return [
                f"  faces rolled: {row['faces_rolled']} of {row['faces']} "
                f"(final face {row['final_face']})"
            ]
        lifted = self.lifted_at
        lines = [
            "  on the table"
            + ("" if row["initial_face"] is None else f" on face {row['initial_face']}")
            + "; "
            + ("never lifted" if lifted is None else f"lifted off it at {lifted:.2f} s")
        ]
        landed = self.landed_at
        if landed is None:
            lines.append("  never came to rest on the palm")
        else:
            rolled = self.palm_rolls()
            lines.append(
                f"  resting on the palm from {self.times[landed]:.2f} s, on face "
                f"{self.faces[landed]}"
            )
            lines.append(
                f"  rolled on the palm: {rolled} face{'' if abs(rolled) == 1 else 's'} "
                f"(final face {row['final_face']}, target {row['target_face']})"
            )
        return lines


def write_video(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: float) -> Path:
    """Write ``frames`` (RGB uint8) to ``path``: MP4 via imageio-ffmpeg, anything else as GIF.

    Raises:
        ValueError: an ``.mp4`` is asked for but imageio-ffmpeg is not installed.
    """
    import imageio.v3 as iio

    out = Path(path)
    _check_video_writer(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() in MP4_SUFFIXES:
        # Even sizes for the H.264 encoder's 4:2:0 colour planes.
        stack = np.stack(frames)
        stack = stack[:, : stack.shape[1] // 2 * 2, : stack.shape[2] // 2 * 2]
        iio.imwrite(out, stack, fps=fps, codec="libx264", macro_block_size=1)
    else:
        # GIF frame durations are in milliseconds (pillow plugin); loop forever.
        iio.imwrite(out, np.stack(frames), duration=1000.0 / fps, loop=0)
    return out


def write_phases(
    frames: Sequence[np.ndarray],
    moments: Sequence[tuple[str, int]],
    frame_every: int,
    path: str | os.PathLike[str],
    title: str = "",
) -> Path:
    """One labelled panel per moment (label, step index) from the video's ``frames`` (one
    every ``frame_every`` steps; the nearest frame at or before each step), side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    height, width = frames[0].shape[:2]
    fig, axes = plt.subplots(
        1, len(moments), figsize=(2.6 * len(moments), 2.6 * height / width + 0.5), squeeze=False
    )
    for ax, (label, step) in zip(axes[0], moments, strict=True):
        ax.imshow(frames[min(step // frame_every, len(frames) - 1)])
        ax.set_title(label, fontsize=10)
        ax.set_axis_off()
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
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
    video: str | os.PathLike[str] | None = "",
    plot: str | os.PathLike[str] | None = "",
    *,
    width: int = 320,
    height: int = 240,
    frame_every: int = 4,
    max_episode_steps: int | None = None,
    camera: str | None = None,
    progress: TextIO | None = None,
    phases: str | os.PathLike[str] | None = None,
) -> DemoResult:
    """Play one episode of ``controller`` and write its video and tilt plot.

    Args:
        controller: A name of :data:`benchmarks.registry.CONTROLLERS`.
        env_id: Gymnasium id.
        env_kwargs: ``gymnasium.make`` keywords; default cube, face 0 -> 2.
        seed: Reset seed.
        video: Video path (``.gif``, or ``.mp4`` with the ``video`` extra); "" the
            environment's default name (:func:`default_files`); None records none.
        plot: Tilt plot PNG path; "" the default name; None draws none.
        width, height: Frame size (px).
        frame_every: Keep one frame every this many env steps.
        max_episode_steps: Override of the registered time limit.
        camera: Scene camera of the video; None takes :data:`DEFAULT_CAMERA`.
        progress: Where to print a progress line every simulated second; None prints none.
        phases: PNG path of labelled pictures of the episode's moments
            (:meth:`DemoResult.phase_steps`, taken from the video's frames); None draws none.

    Raises:
        ValueError: a bad argument, or an MP4 asked for without imageio-ffmpeg (before the
            episode is played).
    """
    os.environ.setdefault("MUJOCO_GL", "egl" if not os.environ.get("DISPLAY") else "glfw")
    import gymnasium as gym

    import palm_roll_env  # noqa: F401  (registers the environments)
    from benchmarks.evaluate import run_episode
    from benchmarks.grid import Cell
    from benchmarks.registry import check_controller

    if frame_every < 1:
        raise ValueError(f"frame_every={frame_every!r} must be >= 1")
    default_video, default_plot = default_files(env_id)
    video = default_video if video == "" else video
    plot = default_plot if plot == "" else plot
    if video is not None:
        _check_video_writer(video)
    if phases is not None and video is None:
        raise ValueError("the phase pictures are taken from the video's frames; give a video")
    check_controller(controller)
    kwargs = dict(DEFAULT_KWARGS if env_kwargs is None else env_kwargs)
    cell = Cell.make(controller, env_id, max_episode_steps=max_episode_steps, **kwargs)
    render = {} if video is None else {"render_mode": "rgb_array", "width": width, "height": height}
    view = DEFAULT_CAMERA if camera is None else camera
    make_kwargs = {**cell.kwargs, **render}
    if video is not None:
        make_kwargs["camera_name"] = view
    env = gym.make(env_id, max_episode_steps=max_episode_steps, **make_kwargs)
    result = DemoResult(row={})
    frames: list[np.ndarray] = []
    next_report = PROGRESS_EVERY

    def on_step(info: dict[str, Any]) -> None:
        nonlocal next_report
        if video is not None and len(result.times) % frame_every == 0:
            frames.append(np.asarray(env.render()))
        time = float(info["time"])
        result.times.append(time)
        result.tilts.append(float(info["palm_tilt"]))
        result.faces.append(int(info["resting_face"]))
        result.on_hand.append(bool(info["on_hand"]))
        result.heights.append(float(info["object_pos"][2]))
        result.touching.append(int(info["contact_count"]) > 0)
        if progress is not None and time >= next_report - 1e-9:
            next_report += PROGRESS_EVERY
            if info["on_hand"]:
                where = "resting on the hand"
            else:
                where = "touching the hand" if info["contact_count"] else "not touching the hand"
            print(
                f"demo: {time:5.2f} s simulated, resting face {info['resting_face']}, {where}, "
                f"palm tilt {math.degrees(info['palm_tilt']):+.1f} deg, {len(frames)} frames",
                file=progress,
                flush=True,
            )

    if progress is not None:
        print(
            f"demo: {controller} on {env_id}, seed {seed}, camera {view}",
            file=progress,
            flush=True,
        )
    try:
        result.row = run_episode(cell, seed, env=env, on_step=on_step)
        result.n_faces = env.unwrapped.simulated_prism.n_faces  # type: ignore[attr-defined]
    finally:
        env.close()
    title = f"{controller} on {env_id}, seed {seed}"
    if video is not None and frames:
        if progress is not None:
            print(f"demo: writing {video} ({len(frames)} frames)", file=progress, flush=True)
        dt = (result.times[-1] - result.times[0]) / max(len(result.times) - 1, 1)
        result.video = write_video(frames, video, fps=1.0 / (dt * frame_every))
        result.frames = len(frames)
        if phases is not None:
            result.phases = write_phases(
                frames, result.phase_steps(), frame_every, phases, title=title
            )
    if plot is not None:
        result.plot = plot_tilt(result.times, result.tilts, result.faces, plot, title)
    return result


# --- command line ---------------------------------------------------------------------------


def add_parser(subparsers: Any) -> None:
    """Add the ``demo`` subcommand to an argparse ``subparsers`` object."""
    from benchmarks.registry import controller_names

    parser = subparsers.add_parser(
        "demo",
        help="one episode to a video and a palm-tilt plot, with a summary",
        description="Play one episode (default: the palm expert on PalmRoll-v0) and write a "
        "video of the camera that follows the hand and a palm-tilt plot.",
    )
    parser.add_argument(
        "--controller",
        default="expert",
        metavar="NAME",
        help=f"the controller played: {', '.join(controller_names())} (default: expert)",
    )
    parser.add_argument(
        "--env-id", default="PalmRoll-v0", help="PalmRoll-v0 (default) or GraspRoll-v0"
    )
    parser.add_argument(
        "--env-kwargs",
        type=json_object,
        default=dict(DEFAULT_KWARGS),
        help="gymnasium.make keywords as JSON (default: cube, face 0 -> 2)",
    )
    parser.add_argument("--seed", type=int, default=0, help="reset seed (default: 0)")
    parser.add_argument(
        "--out",
        default="",
        help="video file: .gif, or .mp4 with the video extra (default: palm_roll_episode.gif, "
        "grasp_roll_episode.gif on GraspRoll-v0)",
    )
    parser.add_argument(
        "--plot",
        default="",
        help="tilt plot PNG (default: palm_roll_tilt.png, grasp_roll_tilt.png on GraspRoll-v0)",
    )
    parser.add_argument(
        "--phases",
        default=None,
        help="also write a PNG of labelled frames: grasp, turn, drop, roll, end on GraspRoll-v0; "
        "start, each roll, end on PalmRoll-v0 (default: none)",
    )
    parser.add_argument("--width", type=int, default=320, help="frame width, px (default: 320)")
    parser.add_argument("--height", type=int, default=240, help="frame height, px (default: 240)")
    parser.add_argument(
        "--frame-every", type=int, default=4, help="env steps per video frame (default: 4)"
    )
    parser.add_argument(
        "--camera",
        default=None,
        choices=CAMERAS,
        help="scene camera of the video (default: follow, which rides with the hand)",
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
            progress=sys.stderr,
            phases=args.phases,
        )
    except (ValueError, gym.error.Error) as exc:
        print(f"palm-roll-bench demo: {exc}", file=sys.stderr)
        return 2
    print(result.summary())
    return 0 if result.row["success"] else 1


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.demo ...`` (the ``demo`` subcommand alone)."""
    return run_alone("demo", add_parser, argv)


if __name__ == "__main__":
    sys.exit(main())
