"""PNG plots and an animated GIF of a wheeled robot's run (a Result, or its results.csv).

The robot's tracking error is taken in the reference's frame (harness/core/metrics.py's
robot_errors, where the robot's figures are computed too): with dx = x - x_r, dy = y - y_r,
c = cos(theta_r) and s = sin(theta_r),

    e_along = c dx + s dy,   e_cross = -s dx + c dy,   e_theta = wrap(theta - theta_r),

so e_along is the robot's lead along the reference's heading, e_cross its offset to the
reference's left, and e_theta the heading error wrapped to (-pi, pi] (headings may be given
wrapped or unwrapped, the error does not depend on it).
"""
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.patches import Polygon
from PIL import Image

from harness.core.metrics import robot_errors
from harness.core.system import split_name

from .figures import columns_of, stacked_panels

# no screen: pyplot resolves its backend at the first figure, so choosing it here, after the
# imports, holds
matplotlib.use("Agg")

# the longest run an animation plays in real time [s]; longer runs are played faster
MAX_ANIMATION_SECONDS = 40.0
# the floor of the log-scale position-error panel [m]
POSITION_ERROR_FLOOR = 1e-6
# the resolution of the animation's frames: 5 x 5 inches at 60 dpi, 300 x 300 pixels
GIF_DPI = 60


def wheel_limit(system, settings=None):
    """The value of a robot system's wheel limit parameter (its view's `wheel_limit`).

    Parameters
    ----------
    system : harness.core.system.System
        A system with a `robot` view.
    settings : dict, optional
        ``{(fmu, variable): value}`` set on top of the system's parameters (--set).

    Returns
    -------
    float or None
        The value as set, else its start value in the FMU's model description (None when
        the view names no limit).
    """
    name = system.robot.wheel_limit
    if not name:
        return None
    fmu, var = split_name(name, "robot wheel_limit")
    limit = {**system.parameters, **(settings or {})}.get((fmu, var))
    if limit is None:
        from fmpy import read_model_description

        md = read_model_description(str(system.fmus[fmu]))
        start = {v.name: v.start for v in md.modelVariables}.get(var)
        limit = None if start is None else float(start)
    return limit


def _column(columns, name):
    try:
        return np.asarray(columns[name], float)
    except KeyError:
        raise KeyError(f"no column {name!r} in the results; they are {sorted(columns)}") from None


def _read(run):
    d = columns_of(run)
    if d["time"].size == 0:
        raise ValueError(f"{run if isinstance(run, (str, Path)) else 'the run'} has no rows")
    return d["time"], d


def _pose_rows(t, every):
    """The indices of the rows nearest to t[0], t[0] + every, ... up to t[-1]."""
    if every is None or every <= 0:
        return np.array([0])
    marks = np.arange(t[0], t[-1] + 1e-9 * max(1.0, abs(t[-1])), every)
    idx = np.clip(np.searchsorted(t, marks), 0, len(t) - 1)
    prev = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[prev] - marks) <= np.abs(t[idx] - marks), prev, idx)
    return np.unique(idx)


def _extent(*xs):
    """(low, high) of each of x and y over all the given (x, y) pairs, and their span."""
    xs_all = np.concatenate([p[0] for p in xs])
    ys_all = np.concatenate([p[1] for p in xs])
    span = max(np.ptp(xs_all), np.ptp(ys_all), 1e-3)
    return (xs_all.min(), xs_all.max()), (ys_all.min(), ys_all.max()), span


def plot_robot(run, out_dir, robot, every=5.0, max_wheel_speed=None):
    """Write path.png, robot_errors.png and commands.png of a robot's run; returns the paths.

    Parameters
    ----------
    run : harness.core.result.Result, or str or pathlib.Path
        The run, or its results.csv (first column ``time``).
    out_dir : str or pathlib.Path
        The folder the PNG files are written to (made if missing).
    robot : harness.core.system.RobotView
        Which columns hold the pose, the reference, the commands and the wheel speeds.
    every : float, optional
        The time between the poses drawn on the path [s].
    max_wheel_speed : float, optional
        The wheels' speed limit [rad/s], drawn as +-limit lines on the wheel-speed panel.

    Returns
    -------
    list of pathlib.Path
        path.png (the x-y paths of the robot, solid, and of the reference, dashed, with
        their poses every `every` seconds as arrows and the start marked),
        robot_errors.png (e_along and e_cross, e_theta, and the position error on a log
        axis, against time) and commands.png (v, omega and, if the run has them, the wheel
        speeds with the +-limit lines).
    """
    t, d = _read(run)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    x, y, theta = (_column(d, n) for n in robot.pose)
    x_r, y_r, theta_r = (_column(d, n) for n in robot.reference)
    written = []

    # path.png
    fig, ax = plt.subplots(figsize=(7, 7))
    # the reference over the robot, so that both show where they coincide
    ax.plot(x, y, "-", color="tab:blue", linewidth=1.2, label="robot")
    ax.plot(x_r, y_r, "--", color="tab:orange", linewidth=1.2, label="reference")
    k = _pose_rows(t, every)
    arrow = 0.06 * _extent((x, y), (x_r, y_r))[2]
    for px, py, pth, colour, width in ((x, y, theta, "tab:blue", 0.007),
                                       (x_r, y_r, theta_r, "tab:orange", 0.004)):
        ax.quiver(px[k], py[k], arrow * np.cos(pth[k]), arrow * np.sin(pth[k]), color=colour,
                  angles="xy", scale_units="xy", scale=1.0, width=width, zorder=3)
    ax.plot(x[0], y[0], "o", color="tab:blue", markersize=7, label="robot start")
    ax.plot(x_r[0], y_r[0], "x", color="tab:orange", markersize=8, label="reference start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"Path of the robot and of the reference (poses every {every:g} s)")
    fig.tight_layout()
    path = out / "path.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    # robot_errors.png
    err = robot_errors(d, robot)
    path = out / "robot_errors.png"
    stacked_panels(t, [
        ([("e_along", err["e_along"], "-"), ("e_cross", err["e_cross"], "-")],
         "position error [m]", False, []),
        ([("e_theta", err["e_theta"], "-")], "e_theta [rad]", False, []),
        ([("|position error|", np.maximum(err["position"], POSITION_ERROR_FLOOR), "-")],
         "|position error| [m]", True, []),
    ], "Tracking errors in the reference's frame", path)
    written.append(path)

    # commands.png
    v, omega = (_column(d, n) for n in robot.command)
    panels = [([(robot.command[0], v, "-")], "v [m/s]", False, []),
              ([(robot.command[1], omega, "-")], "omega [rad/s]", False, [])]
    if robot.wheel_speeds is not None:
        limit = max_wheel_speed
        hlines = [] if limit is None else [(f"+-{limit:g} rad/s", limit, "--"),
                                           (None, -limit, "--")]
        panels.append(([(n, _column(d, n), "-") for n in robot.wheel_speeds],
                       "wheel speed [rad/s]", False, hlines))
    path = out / "commands.png"
    stacked_panels(t, panels, "Commands" + (" and wheel speeds" if robot.wheel_speeds else ""), path)
    written.append(path)
    return written


class _PalettedGifWriter(PillowWriter):
    """A PillowWriter whose frames share one palette, those of the first frame's colours.

    Each frame is reduced to the palette as it is grabbed (a quarter of an RGB frame's
    memory), and the GIF is saved with Pillow's optimisation, so that each frame after the
    first stores the pixels that changed only: a few kilobytes a frame.
    """

    colours = 63  # and one palette entry left free for the transparency of unchanged pixels

    def setup(self, fig, outfile, dpi=None):
        super().setup(fig, outfile, dpi=dpi)
        self._palette = None

    def grab_frame(self, **savefig_kwargs):
        # the figure is made at the writer's dpi, so its canvas is the frame: drawn once a
        # frame (FuncAnimation has drawn it already unless it is stale), where savefig would
        # draw it twice more
        canvas = self.fig.canvas
        if self.fig.dpi != self.dpi:
            super().grab_frame(**savefig_kwargs)
            frame = self._frames.pop().convert("RGB")
        else:
            if self.fig.stale:
                canvas.draw()
            frame = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(),
                                     "raw", "RGBA", 0, 1).convert("RGB")
        if self._palette is None:
            self._palette = frame.quantize(self.colours, method=Image.Quantize.MEDIANCUT,
                                           dither=Image.Dither.NONE)
        self._frames.append(frame.quantize(palette=self._palette, dither=Image.Dither.NONE))

    def finish(self):
        self._frames[0].save(
            self.outfile, save_all=True, append_images=self._frames[1:],
            duration=int(1000 / self.fps), loop=0, optimize=True,
            palette=bytes(self._palette.getpalette()))


def _triangle(x, y, theta, size):
    """The corners of an isosceles triangle at (x, y) pointing along theta [m]."""
    c, s = np.cos(theta), np.sin(theta)
    body = np.array([[1.0, 0.0], [-0.6, 0.5], [-0.6, -0.5]]) * size
    return np.column_stack([x + c * body[:, 0] - s * body[:, 1],
                            y + s * body[:, 0] + c * body[:, 1]])


def _frame_rows(t, fps, duration):
    """The rows an animation shows: at most fps * min(duration or the run's length, 40 s)."""
    span = (t[-1] - t[0]) if duration is None else float(duration)
    n = int(np.floor(fps * min(span, MAX_ANIMATION_SECONDS) + 1e-9))
    n = max(1, min(n, len(t)))
    return np.unique(np.round(np.linspace(0, len(t) - 1, n)).astype(int))


def animate_robot(run, out_path, robot, fps=20, duration=None):
    """Write an animated GIF of a robot's run; returns its path.

    The reference path is drawn whole, the robot's trail grows, and the current poses of
    the robot and of the reference are drawn as triangles under a time label.

    Parameters
    ----------
    run : harness.core.result.Result, or str or pathlib.Path
        The run, or its results.csv (first column ``time``).
    out_path : str or pathlib.Path
        The GIF file to write (its folder is made if missing).
    robot : harness.core.system.RobotView
        Which columns hold the pose and the reference.
    fps : int, optional
        The GIF's frames per second.
    duration : float, optional
        How long the GIF plays [s]; by default the run's length, so that it plays in real
        time. Either is capped at 40 s: the GIF has at most fps * min(duration, 40) frames,
        rows evenly subsampled, the first and the last among them.

    Returns
    -------
    pathlib.Path
        `out_path`.
    """
    t, d = _read(run)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    x, y, theta = (_column(d, n) for n in robot.pose)
    x_r, y_r, theta_r = (_column(d, n) for n in robot.reference)
    rows = _frame_rows(t, fps, duration)

    (x_lo, x_hi), (y_lo, y_hi), span = _extent((x, y), (x_r, y_r))
    size = 0.05 * span
    half = 0.5 * span + 2.0 * size
    cx, cy = 0.5 * (x_lo + x_hi), 0.5 * (y_lo + y_hi)

    fig, ax = plt.subplots(figsize=(5, 5), dpi=GIF_DPI)
    ax.plot(x_r, y_r, "--", color="tab:orange", linewidth=1.0, label="reference")
    (trail,) = ax.plot([], [], "-", color="tab:blue", linewidth=1.2, label="robot")
    ref_pose = Polygon(_triangle(x_r[0], y_r[0], theta_r[0], size), closed=True,
                       color="tab:orange", zorder=3)
    robot_pose = Polygon(_triangle(x[0], y[0], theta[0], size), closed=True,
                         color="tab:blue", zorder=4)
    ax.add_patch(ref_pose)
    ax.add_patch(robot_pose)
    label = ax.text(0.03, 0.96, "", transform=ax.transAxes, va="top", fontsize=10)
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()

    def draw(k):
        trail.set_data(x[:k + 1], y[:k + 1])
        ref_pose.set_xy(_triangle(x_r[k], y_r[k], theta_r[k], size))
        robot_pose.set_xy(_triangle(x[k], y[k], theta[k], size))
        label.set_text(f"t = {t[k]:6.2f} s")
        return trail, ref_pose, robot_pose, label

    anim = FuncAnimation(fig, draw, frames=[int(k) for k in rows], init_func=lambda: draw(0),
                         blit=False, repeat=False, cache_frame_data=False)
    anim.save(out, writer=_PalettedGifWriter(fps=fps), dpi=GIF_DPI)
    plt.close(fig)
    return out
