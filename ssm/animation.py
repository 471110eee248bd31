"""``ssm animate``: a replay of a run as a GIF (pillow) or MP4 (ffmpeg via imageio-ffmpeg), drawn from the run
folder (:func:`ssm.replay.load_replay`): the arena of :class:`ssm.figures.ArenaView` at each
frame above the reward (or total uncertainty) trace with a cursor at the frame's time."""

from __future__ import annotations

import itertools
import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ssm.figure_style import label, paper
from ssm.figures import ArenaView, run_title
from ssm.replay import Replay
from ssm.validation import ConfigError

FORMATS = (".gif", ".mp4")
MAX_FRAMES = 3000  # ~5 min of video at 10 frames/s; more is a mistake, not a replay


def _has_ffmpeg() -> bool:
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()  # its own binary, or IMAGEIO_FFMPEG_EXE, or PATH's
    except (ImportError, RuntimeError):
        return False
    return True


def default_speed(duration: float, longest_s: float = 30.0) -> float:
    """10 seconds of mission per second of replay, or faster so that it lasts at most
    ``longest_s``."""
    return max(10.0, duration / longest_s)


def frame_times(duration: float, fps: float, speed: float) -> np.ndarray:
    """The mission times shown: ``speed`` seconds of mission per second of video."""
    step = speed / fps
    return np.arange(0.0, duration + 1e-9, step) if duration > 0 else np.zeros(1)


def check_options(out: Path, fps: float, speed: float, dpi: int) -> None:
    """One-line errors for what cannot be written, before any frame is drawn."""
    if out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {out}: a replay is written as {' or '.join(FORMATS)}; "
                          f"allowed: a file name ending in {' or '.join(FORMATS)}")
    if out.suffix.lower() == ".mp4" and not _has_ffmpeg():
        raise ConfigError(f"--out {out}: writing MP4 needs imageio-ffmpeg (pip "
                          "install imageio-ffmpeg); allowed: a .gif file")
    for name, value, low, high in (("--fps", fps, 1, 60), ("--speed", speed, 0.1, 1000),
                                   ("--dpi", dpi, 30, 300)):
        if not low <= value <= high:
            raise ConfigError(f"{name} = {value:g} is not allowed; allowed: {low} to {high}")
    if out.exists() and out.is_dir():
        raise ConfigError(f"--out {out} is a folder; allowed: a file name ending in "
                          f"{' or '.join(FORMATS)}")


def animate(replay: Replay, out: Path, *, fps: float = 10.0, speed: float = 10.0,
            dpi: int = 150, on_frame: Callable[[int, int], None] | None = None) -> Path:
    """Write the replay of ``replay`` to ``out`` (.gif or .mp4): ``speed`` seconds of
    mission per second of video at ``fps`` frames per second; ``on_frame(i, n)`` after
    each frame. Returns ``out``; a replay that stops half-way leaves no file."""
    out = Path(out)
    check_options(out, fps, speed, dpi)
    times = frame_times(replay.duration, fps, speed)
    if len(times) > MAX_FRAMES:
        raise ConfigError(f"--speed {speed:g} at --fps {fps:g} makes {len(times)} frames of a "
                          f"{replay.duration:g} s mission; allowed: at most {MAX_FRAMES} "
                          f"(e.g. --speed {replay.duration * fps / MAX_FRAMES:.3g} or more)")
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")
    frames = _frames(replay, times, speed, dpi)
    try:
        if out.suffix.lower() == ".gif":
            _write_gif(partial, frames, fps, len(times), on_frame)
        else:
            _write_mp4(partial, frames, fps, len(times), on_frame)
        partial.replace(out)
    finally:
        frames.close()
        partial.unlink(missing_ok=True)
    return out


def _frames(replay: Replay, times: np.ndarray, speed: float, dpi: int) -> Iterator[np.ndarray]:
    """The frames as RGB arrays. What does not move (axes, labels, legend, colour bar) is
    drawn once; each frame restores it and draws only the arena's artists and the trace's
    cursor (blitting: text rendering would otherwise take most of the time)."""
    fig, view, trace, clock = _figure(replay, dpi)
    done, cursor = trace
    moving = [*view.artists(), done, cursor, clock]
    canvas = fig.canvas
    try:
        with paper():  # the first draw lays out the ticks in the style
            for a in moving:
                a.set_animated(True)
            canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
        for t in times:
            frame = replay.frame(float(t), view.window)
            view.update(frame)
            k = replay.step_at(float(t))
            done.set_data(replay.times[:k + 1], replay.series[:k + 1])
            cursor.set_xdata([frame.time, frame.time])
            clock.set_text(f"t = {frame.time:.1f} s   ({speed:g}x real time)")
            canvas.restore_region(background)
            for a in moving:
                fig.draw_artist(a)
            yield np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
    finally:
        plt.close(fig)


def _figure(replay: Replay, dpi: int):
    """The replay's figure: the arena with its colour bar and legend above the trace."""
    with paper():
        fig = plt.figure(figsize=(5.0, 5.6), dpi=dpi)
        gs = fig.add_gridspec(2, 1, height_ratios=(4.0, 1.0), hspace=0.3)
        ax = fig.add_subplot(gs[0])
        view = ArenaView(ax, replay)
        view.colourbar(fig)
        fig.suptitle(textwrap.fill(run_title(replay.summary, replay.kind), 80), fontsize=7)
        fig.legend(handles=view.legend_handles(), loc="lower center", ncol=3, fontsize=6,
                   handletextpad=0.4, columnspacing=1.0)
        trace_ax = fig.add_subplot(gs[1])
        trace_ax.plot(replay.times, replay.series, color="0.75", lw=0.8)
        (done,) = trace_ax.plot([], [], color="k", lw=1.0)
        cursor = trace_ax.axvline(0.0, color="tab:red", lw=0.8)
        trace_ax.set_xlim(0, max(replay.duration, 1e-9))
        name = "total_uncertainty" if replay.kind == "evasive" else "reward"
        trace_ax.set_ylabel(label(name).split(" (")[0])
        trace_ax.set_xlabel(label("t") + "   (black: so far; grey: the rest of the mission)")
        trace_ax.grid(alpha=0.3)
        fig.subplots_adjust(left=0.13, right=0.8, top=0.89, bottom=0.2)
        clock = ax.text(0.5, 1.01, "", transform=ax.transAxes, ha="center", va="bottom")
    return fig, view, (done, cursor), clock


def _write_gif(path: Path, frames: Iterator[np.ndarray], fps: float, n: int,
               on_frame: Callable[[int, int], None] | None) -> None:
    from PIL import Image

    images = []
    for i, rgb in enumerate(frames):
        # 8-bit colour per frame (a GIF holds no more); fast octree keeps this cheap
        images.append(Image.fromarray(rgb).quantize(255, method=Image.Quantize.FASTOCTREE))
        if on_frame is not None:
            on_frame(i + 1, n)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0)


def _write_mp4(path: Path, frames: Iterator[np.ndarray], fps: float, n: int,
               on_frame: Callable[[int, int], None] | None) -> None:
    import imageio_ffmpeg

    first = next(frames)
    h, w = first.shape[0] // 2 * 2, first.shape[1] // 2 * 2  # H.264 in yuv420p: even sizes
    sink = imageio_ffmpeg.write_frames(str(path), (w, h), fps=fps, codec="libx264",
                                       macro_block_size=1, output_params=["-f", "mp4"])
    sink.send(None)
    try:
        for i, rgb in enumerate(itertools.chain([first], frames)):
            sink.send(np.ascontiguousarray(rgb[:h, :w]))
            if on_frame is not None:
                on_frame(i + 1, n)
    finally:
        sink.close()
