"""Comparison figures of one scenario: paths (one panel per compared variant), formation errors,
control inputs and law diagnostics (variants overlaid, one colour each). Every seed of a variant
is drawn: its paths thin, its time series as thin lines with their median over seeds bold, and the
figure title says so. Look and labels come from `style`; command channels are named by the law's
own declaration (`Controller.command_channels`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle

from formation_mj.batch import style
from formation_mj.control.channels import Channel, default_channels

if TYPE_CHECKING:
    from formation_mj.scenario.schema import ObstacleSpec

MAX_DIAG_AXES = 24
PATH_PANEL_IN = 4.2  # side of one path panel [in]
SAME_RTOL = 1e-6  # inputs of a robot this close in every variant are drawn once


@dataclass(frozen=True)
class Shown:
    """One compared variant: its legend label and the trajectory arrays of each of its seeds that
    has one (`traj` is the first, which names the robots and laws)."""

    label: str
    trajs: tuple[Mapping[str, np.ndarray], ...]

    def __post_init__(self) -> None:
        if isinstance(self.trajs, Mapping):  # one run given as it is
            object.__setattr__(self, "trajs", (self.trajs,))

    @property
    def traj(self) -> Mapping[str, np.ndarray]:
        return self.trajs[0]

    def get(self, key: str, seed: int = 0) -> np.ndarray:
        """Per-sample array `key` of one seed cut to the samples of `t` (a failed run's arrays may run on)."""
        traj = self.trajs[seed]
        return np.asarray(traj[key])[: len(traj["t"])]

    def seeds(self, values: Callable[[Mapping[str, np.ndarray]], np.ndarray | None]) \
            -> tuple[np.ndarray, list[np.ndarray]]:
        """`values(traj)` of every seed on the longest seed's time axis (NaN where a seed has no sample);
        seeds for which `values` gives None are left out."""
        t = max((np.asarray(tr["t"], float) for tr in self.trajs), key=len)
        out = []
        for tr in self.trajs:
            y = values(tr)
            if y is None:
                continue
            y = np.asarray(y, float)[: len(tr["t"])]
            out.append(np.concatenate([y, np.full(len(t) - len(y), np.nan)]))
        return t, out


def seed_count(runs: Sequence[Shown]) -> str:
    """`3 seeds per variant` (`2–3 seeds` where variants differ)."""
    n = sorted({len(r.trajs) for r in runs}) or [0]
    count = f"{n[0]}" if len(n) == 1 else f"{n[0]}–{n[-1]}"
    return f"{count} seed{'s' if n[-1] != 1 else ''} per variant"


def seed_note(runs: Sequence[Shown]) -> str:
    """The figure title's line that says which seeds are drawn."""
    if max((len(r.trajs) for r in runs), default=1) == 1:
        return seed_count(runs)
    return f"every seed drawn ({seed_count(runs)}): thin lines each seed, bold their median"


def seed_lines(ax, t: np.ndarray, ys: Sequence[np.ndarray], colour: Any, gid: str, *, lw: float = 1.0,
               wrap: bool = False) -> Line2D | None:
    """Each seed's series as a thin line (`gid` `seed:<gid>:<s>`) and, with two or more seeds, their
    median bold (`median:<gid>`); a wrapped angle is drawn without lines across ±180°."""
    def plot(y: np.ndarray, **kw: Any) -> Line2D:
        tt, yy = style.decimate(t, y)
        tt, yy = style.break_times(tt, yy) if wrap else (tt, yy)
        return ax.plot(tt, yy, color=colour, **kw)[0]

    if not ys:
        return None
    if len(ys) == 1:
        return plot(ys[0], lw=lw, gid=f"seed:{gid}:0")
    for s, y in enumerate(ys):
        plot(y, lw=0.5, alpha=style.RAW_ALPHA + 0.1, gid=f"seed:{gid}:{s}")
    stack = np.vstack(ys)
    with np.errstate(all="ignore"):
        have = np.isfinite(stack).any(axis=0)
        median = np.full(stack.shape[1], np.nan)
        if wrap:  # the median of an angle near ±180° is taken unwrapped about the first seed
            ref = stack[0]
            stack = ref + style.wrap_deg(np.radians(stack - ref))
            median[have] = style.wrap_deg(np.radians(np.nanmedian(stack[:, have], axis=0)))
        else:
            median[have] = np.nanmedian(stack[:, have], axis=0)
    return plot(median, lw=lw + 0.3, gid=f"median:{gid}")


def _names(traj: Mapping[str, np.ndarray]) -> list[str]:
    return [str(n) for n in traj["robot_names"]]


def _axes(fig: Figure, n: int, ncols: int, **kw) -> list:
    nrows, ncols = style.grid_shape(n, ncols)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw).ravel().tolist()
    for ax in axes[n:]:
        ax.set_visible(False)
    return axes[:n]


def _obstacles(ax, obstacles: Sequence[ObstacleSpec]) -> None:
    for o in obstacles:
        if getattr(o, "shape", "cylinder") == "box":
            hx, hy = o.half_size[0], o.half_size[1]
            ax.add_patch(Rectangle((o.pos[0] - hx, o.pos[1] - hy), 2 * hx, 2 * hy, angle=math.degrees(o.yaw),
                                   rotation_point="center", color="0.6", alpha=0.5, lw=0))
        else:
            ax.add_patch(Circle((o.pos[0], o.pos[1]), o.footprint_radius, color="0.6", alpha=0.5, lw=0))


def path_figure(runs: Sequence[Shown], title: str, obstacles: Sequence[ObstacleSpec] = (), width: float | None = None) \
        -> Figure:
    """x-y paths, one panel per variant: each robot in its own colour (every seed; the first bold,
    the others thin), start ○ and end ■ marked and the robot named at its end, the leader
    reference dashed, obstacles grey."""
    n = max(len(runs), 1)
    fig, _, ncols = style.grid(n, 3, PATH_PANEL_IN, PATH_PANEL_IN, width, extra_h=0.8)
    style.suptitle(fig, f"{title}: paths\n" + seed_note(runs).replace("lines each seed, bold their median",
                                                                        "lines the other seeds, bold the first"))
    axes = _axes(fig, n, ncols)
    handles: dict[str, Line2D] = {}
    for ax, run in zip(axes, runs, strict=False):
        _obstacles(ax, obstacles)
        ref = np.asarray(run.get("reference"), float)
        if np.isfinite(ref).any():
            handles["leader reference"], = ax.plot(ref[:, 0], ref[:, 1], ls="--", color="0.45", lw=0.8)
        for seed in range(len(run.trajs) - 1, -1, -1):  # the first seed on top
            pos = np.asarray(run.get("pose", seed), float)
            for i, name in enumerate(_names(run.trajs[seed])):
                ok = np.isfinite(pos[:, i, 0])
                if not ok.any():
                    continue
                xy, c = pos[ok, i, :2], style.robot_colour(i)
                if seed:
                    ax.plot(xy[:, 0], xy[:, 1], color=c, lw=0.6, alpha=0.5, gid=f"path:{run.label}:{name}:{seed}")
                    continue
                handles[name], = ax.plot(xy[:, 0], xy[:, 1], color=c, lw=1.3, gid=f"path:{run.label}:{name}")
                handles["start"], = ax.plot(*xy[0], ls="none", marker="o", mfc="white", mec=c, ms=6, mew=1.3)
                handles["end"], = ax.plot(*xy[-1], ls="none", marker="s", color=c, ms=5)
                ax.annotate(name, xy[-1], xytext=(4, 4), textcoords="offset points", fontsize=style.FONT_SIZE,
                            color=c, annotation_clip=True)
        style.style_axes(ax, style.X_LABEL, style.Y_LABEL, run.label)
    _same_limits(axes)
    for key in ("start", "end"):  # neutral markers in the legend: the colour names the robot
        if key in handles:
            h = handles.pop(key)
            handles[key] = Line2D([], [], ls="none", marker=h.get_marker(), mfc="white" if key == "start" else "0.3",
                                  mec="0.3", color="0.3", ms=h.get_markersize())
    style.figure_legend(fig, list(handles.values()), list(handles), 6)
    return fig


def _leader_with_reference(runs: Sequence[Shown]) -> str | None:
    return next((n for r in runs for n, role in zip(_names(r.traj), r.traj["roles"], strict=True)
                 if str(role) == "leader" and np.isfinite(np.asarray(r.traj["tracking_error"], float)).any()), None)


def _column(name: str, key: str, scale: float = 1.0) -> Callable[[Mapping[str, np.ndarray]], np.ndarray | None]:
    """Robot `name`'s column of per-sample array `key` (times `scale`) in one seed's trajectory."""
    def get(traj: Mapping[str, np.ndarray]) -> np.ndarray | None:
        names = _names(traj)
        if name not in names:
            return None
        a = np.asarray(traj[key], float)
        return scale * (a if a.ndim == 1 else a[:, names.index(name)])
    return get


def error_figure(runs: Sequence[Shown], title: str, width: float | None = None) -> Figure:
    """Per follower: distance error l - l_d [mm] and bearing error ψ - ψ_d [°], wrapped to
    (-180°, 180°] as stored; the leader's tracking error [mm] in the first row when it has a
    reference. Every seed: thin lines, their median bold."""
    followers = _followers(runs)
    leader = _leader_with_reference(runs)
    rows = ([leader] if leader else []) + followers
    fig = style.figure(*_row_size(2, 4.0, 2.2, max(len(rows), 1), width))
    style.suptitle(fig, f"{title}: formation errors\n{seed_note(runs)}")
    if not rows:
        ax = fig.add_subplot()
        ax.set_axis_off()
        ax.set_title("no followers and no leader reference")
        return fig
    grid = fig.subplots(len(rows), 2, squeeze=False, sharex=True)
    handles = {}
    for row, name in enumerate(rows):
        ax_l, ax_psi = grid[row]
        if name == leader:
            ax_psi.set_visible(False)
        ax_l.set_gid(f"axes:{name}:{'tracking' if name == leader else 'distance'}")
        ax_psi.set_gid(f"axes:{name}:bearing")
        for k, run in enumerate(runs):
            c, gid = style.variant_colour(k), f"{run.label}:{name}"
            if name == leader:
                line = seed_lines(ax_l, *run.seeds(_column(name, "tracking_error", style.LENGTH_SCALE)), c,
                                  f"{gid}:tracking")
            else:
                line = seed_lines(ax_l, *run.seeds(_column(name, "distance_error", style.LENGTH_SCALE)), c,
                                  f"{gid}:distance")
                t, psi = run.seeds(_column(name, "bearing_error"))
                seed_lines(ax_psi, t, [style.wrap_deg(y) for y in psi], c, f"{gid}:bearing", wrap=True)
            if line is not None:
                handles[run.label] = line
        if name == leader:
            style.style_axes(ax_l, style.T_LABEL, style.TRACKING_ERROR_LABEL, f"{name}: leader tracking error")
        else:
            style.style_axes(ax_l, style.T_LABEL, style.DISTANCE_ERROR_LABEL, f"{name}: distance error")
            style.style_axes(ax_psi, style.T_LABEL, style.BEARING_ERROR_LABEL, f"{name}: bearing error")
    style.variant_legend(fig, list(handles.values()), list(handles))
    return fig


def command_channels(traj: Mapping[str, np.ndarray], i: int) -> tuple[Channel, ...]:
    """The channels of robot i's command: its law's declaration, else those of the command kind."""
    from formation_mj.control.controllers import get_controller

    width = _width(traj, i)
    kind = str(traj["command_kind"][i]) if "command_kind" in traj else ""
    try:
        law = get_controller(str(traj["controllers"][i]))
    except (KeyError, IndexError):  # a plugin law not loaded in this process
        return default_channels(kind, width)
    return law.command_channels(kind, width)


def input_figure(runs: Sequence[Shown], title: str, width: float | None = None) -> Figure:
    """Per robot (rows): each channel of its law's command, then the norm of the delivered wheel
    torques. Each variant: every seed's raw trace thin, and the median over seeds of their moving
    averages over `style.SMOOTH_S` bold, so a chattering input does not hide the others; a robot
    whose inputs are the same in every variant is drawn once."""
    names = list(dict.fromkeys(n for r in runs for n in _names(r.traj)))
    columns: dict[str, list[Channel]] = {}
    for name in names:
        by_label: dict[str, Channel] = {}
        for r in runs:
            if name in _names(r.traj):
                for ch in command_channels(r.traj, _names(r.traj).index(name)):
                    by_label.setdefault(ch.label, ch)
        columns[name] = list(by_label.values())
    ncols = max(len(c) for c in columns.values()) + 1 if columns else 1
    fig = style.figure(*_row_size(ncols, 3.3, 2.1, max(len(names), 1), width))
    style.suptitle(fig, f"{title}: control inputs\nthin: each seed's raw input; bold: the median over seeds of the "
                        f"{style.SMOOTH_S:g} s moving averages ({seed_count(runs)})")
    grid = fig.subplots(max(len(names), 1), ncols, squeeze=False, sharex=True)
    handles: dict[str, Line2D] = {}
    for row, name in enumerate(names):
        axes = grid[row]
        chans = columns[name]
        for ax in axes[len(chans):-1]:
            ax.set_visible(False)
        shown = [(k, r) for k, r in enumerate(runs) if name in _names(r.traj)]
        same = len(shown) > 1 and all(_inputs_equal(shown[0][1], r, name) for _, r in shown[1:])
        for k, run in shown[:1] if same else shown:
            i, c = _names(run.traj).index(name), style.variant_colour(k)
            for j, ch in enumerate(command_channels(run.traj, i)):
                ax = axes[[x.label for x in chans].index(ch.label)]
                line = _smoothed_seeds(ax, run, partial(_command, name=name, j=j), c, f"{run.label}:{name}:{j}")
                if line is not None:
                    handles.setdefault(run.label, line)
            _smoothed_seeds(axes[-1], run, partial(_torque_norm_of, name=name), c, f"{run.label}:{name}:torque")
        law = str(shown[0][1].traj["controllers"][_names(shown[0][1].traj).index(name)]) if same else ""
        note = f"\n({law}, same in every variant)" if same else ""
        for ch, ax in zip(chans, axes, strict=False):
            style.style_axes(ax, style.T_LABEL, ch.label, f"{name}: {ch.name}{note}")
        style.style_axes(axes[-1], style.T_LABEL, style.TORQUE_NORM_LABEL, f"{name}: wheel torque norm")
    style.variant_legend(fig, list(handles.values()), list(handles))
    return fig


def _command(traj: Mapping[str, np.ndarray], name: str, j: int) -> np.ndarray | None:
    names = _names(traj)
    if name not in names:
        return None
    cmd = np.asarray(traj["command"][: len(traj["t"]), names.index(name), :], float)
    return cmd[:, j] if j < cmd.shape[1] else None


def _series(traj: Mapping[str, np.ndarray], key: str) -> np.ndarray | None:
    return traj.get(key)


def _torque_norm_of(traj: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    names = _names(traj)
    return _torque_norm(traj, names.index(name)) if name in names else None


def _smoothed_seeds(ax, run: Shown, values: Callable[[Mapping[str, np.ndarray]], np.ndarray | None], colour: Any,
                    gid: str) -> Line2D | None:
    """Every seed's raw series thin (`seed:<gid>:<s>`) and the median of their moving averages bold."""
    t, ys = run.seeds(values)
    if not ys:
        return None
    for s, y in enumerate(ys):
        ax.plot(*style.decimate(t, y), color=colour, lw=0.5, alpha=style.RAW_ALPHA, gid=f"seed:{gid}:{s}")
    smooth = np.vstack([style.moving_average(t, y) for y in ys])
    with np.errstate(all="ignore"):
        have = np.isfinite(smooth).any(axis=0)
        median = np.full(smooth.shape[1], np.nan)
        median[have] = np.nanmedian(smooth[:, have], axis=0)
    return ax.plot(*style.decimate(t, median), color=colour, lw=1.3, gid=f"median:{gid}")[0]


def diagnostics_figure(runs: Sequence[Shown], title: str, width: float | None = None) -> Figure | None:
    """The laws' diagnostic signals (`diag/<robot>/<signal>`: sliding surfaces, observer
    estimates), one axes per signal, with the unit the law declares (`Controller.signal_units`);
    every seed thin, their median bold; None when no run has any."""
    keys = list(dict.fromkeys(k for r in runs for k in r.traj if k.startswith("diag/")))[:MAX_DIAG_AXES]
    if not keys:
        return None
    fig, _, ncols = style.grid(len(keys), 4, 3.2, 2.1, width)
    style.suptitle(fig, f"{title}: law diagnostics\n{seed_note(runs)}")
    handles: dict[str, Line2D] = {}
    for ax, key in zip(_axes(fig, len(keys), ncols, sharex=True), keys, strict=True):
        robot, _, signal = key[len("diag/"):].partition("/")
        laws = []
        for k, run in enumerate(runs):
            if key in run.traj:
                line = seed_lines(ax, *run.seeds(partial(_series, key=key)), style.variant_colour(k),
                                  f"{run.label}:{key}")
                if line is not None:
                    handles.setdefault(run.label, line)
                names = _names(run.traj)
                if robot in names:
                    laws.append(str(run.traj["controllers"][names.index(robot)]))
        laws = list(dict.fromkeys(laws))
        units = {_signal_unit(law, signal) for law in laws}
        unit = units.pop() if len(units) == 1 else "–"  # laws that disagree on a unit get none
        style.style_axes(ax, style.T_LABEL, f"{style.signal_symbol(signal)} [{unit}]",
                         f"{robot}: {signal} ({', '.join(laws)})")
    style.variant_legend(fig, list(handles.values()), list(handles))
    return fig


def scenario_figures(runs: Sequence[Shown], title: str, obstacles: Sequence[ObstacleSpec] = (),
                     width: float | None = None) -> dict[str, Figure]:
    """All figures of one scenario by short name: paths, errors, inputs (and diagnostics), at a
    figure `width` in inches (None: each panel at its natural size)."""
    figs = {"paths": path_figure(runs, title, obstacles, width), "errors": error_figure(runs, title, width),
            "inputs": input_figure(runs, title, width)}
    diag = diagnostics_figure(runs, title, width)
    if diag is not None:
        figs["diagnostics"] = diag
    return figs


def save(fig: Figure, stem: str | Path, formats: Sequence[str] = ("png",)) -> list[Path]:
    """Write a figure in each format (`stem.png`, `stem.pdf`, ...), atomically."""
    return style.save(fig, stem, formats)


def _same_limits(axes: list) -> None:
    """Equal scales and the same window on every path panel (shared axes cannot keep equal aspect)."""
    boxes = [ax.dataLim for ax in axes if np.isfinite(ax.dataLim.bounds).all() and ax.has_data()]
    if not boxes:
        return
    x0, x1 = min(b.x0 for b in boxes), max(b.x1 for b in boxes)
    y0, y1 = min(b.y0 for b in boxes), max(b.y1 for b in boxes)
    pad = 0.06 * max(x1 - x0, y1 - y0, 1e-3)
    for ax in axes:
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.set_aspect("equal", adjustable="box")


def _signal_unit(law: str, signal: str) -> str:
    from formation_mj.control.controllers import get_controller

    try:
        return get_controller(law).signal_units.get(signal, "–")
    except KeyError:
        return "–"


def _row_size(ncols: int, panel_w: float, row_h: float, nrows: int, width: float | None) -> tuple[float, float]:
    """Width and height of a figure of `nrows` rows of `ncols` fixed columns: panels of `panel_w`
    in, or the given `width` shared by the columns (rows shrink with it, to a floor)."""
    w = panel_w * ncols if width is None else width
    h = row_h if width is None else max(1.5, row_h * w / (panel_w * ncols))
    return w, h * nrows + 0.9


def _followers(runs: Sequence[Shown]) -> list[str]:
    out: dict[str, None] = {}
    for r in runs:
        for name, role in zip(_names(r.traj), r.traj["roles"], strict=True):
            if str(role) == "follower":
                out[name] = None
    return list(out)


def _width(traj: Mapping[str, np.ndarray], i: int) -> int:
    cmd = np.asarray(traj["command"][: len(traj["t"]), i, :], float)
    used = np.nonzero(np.isfinite(cmd).any(axis=0))[0]
    return int(used[-1]) + 1 if used.size else 1


def _torque_norm(traj: Mapping[str, np.ndarray], i: int) -> np.ndarray | None:
    tau = np.asarray(traj["torque_delivered"][: len(traj["t"]), i, :], float)
    used = np.isfinite(tau).any(axis=0)
    if not used.any():
        return None
    norm = np.sqrt(np.sum(np.where(np.isfinite(tau[:, used]), tau[:, used], 0.0) ** 2, axis=1))
    norm[~np.isfinite(tau[:, used]).all(axis=1)] = np.nan
    return norm


def _inputs_equal(a: Shown, b: Shown, name: str) -> bool:
    ia, ib = _names(a.traj).index(name), _names(b.traj).index(name)
    ca, cb = a.get("command")[:, ia, :], b.get("command")[:, ib, :]
    # the leader of a MuJoCo scene shares the solver with its followers: equal to rounding only
    return ca.shape == cb.shape and np.allclose(ca, cb, rtol=SAME_RTOL, atol=0.0, equal_nan=True)
