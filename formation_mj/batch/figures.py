"""Comparison figures of one scenario: paths (one panel per compared variant), formation errors,
control inputs and law diagnostics (variants overlaid, one colour each). Look and labels come from
`style`; command channels are named by the law's own declaration (`Controller.command_channels`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle

from formation_mj.batch import style
from formation_mj.control.channels import Channel, default_channels

MAX_DIAG_AXES = 24
PATH_PANEL_IN = 4.2  # side of one path panel [in]
SAME_RTOL = 1e-6  # inputs of a robot this close in every variant are drawn once


@dataclass(frozen=True)
class Shown:
    """One compared run: its legend label and trajectory arrays."""

    label: str
    traj: Mapping[str, np.ndarray]

    def get(self, key: str) -> np.ndarray:
        """Per-sample array `key` cut to the samples of `t` (a failed run's arrays may run on)."""
        return np.asarray(self.traj[key])[: len(self.traj["t"])]


def _names(traj: Mapping[str, np.ndarray]) -> list[str]:
    return [str(n) for n in traj["robot_names"]]


def _axes(fig: Figure, n: int, ncols: int, **kw) -> list:
    nrows, ncols = style.grid_shape(n, ncols)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw).ravel().tolist()
    for ax in axes[n:]:
        ax.set_visible(False)
    return axes[:n]


def _obstacles(ax, obstacles: Sequence[object]) -> None:
    for o in obstacles:
        if getattr(o, "shape", "cylinder") == "box":
            hx, hy = o.half_size[0], o.half_size[1]
            ax.add_patch(Rectangle((o.pos[0] - hx, o.pos[1] - hy), 2 * hx, 2 * hy, angle=math.degrees(o.yaw),
                                   rotation_point="center", color="0.6", alpha=0.5, lw=0))
        else:
            ax.add_patch(Circle(tuple(o.pos[:2]), o.footprint_radius, color="0.6", alpha=0.5, lw=0))


def path_figure(runs: Sequence[Shown], title: str, obstacles: Sequence[object] = ()) -> Figure:
    """x-y paths, one panel per variant: each robot in its own colour, start ○ and end ■ marked
    and the robot named at its end, the leader reference dashed, obstacles grey."""
    n = max(len(runs), 1)
    ncols = min(n, 3)
    nrows = math.ceil(n / ncols)
    fig = style.figure(PATH_PANEL_IN * ncols, PATH_PANEL_IN * nrows + 0.7)
    fig.suptitle(f"{title}: paths", fontsize=style.FONT_SIZE + 2)
    axes = _axes(fig, n, ncols)
    handles: dict[str, Line2D] = {}
    for ax, run in zip(axes, runs, strict=False):
        _obstacles(ax, obstacles)
        ref = np.asarray(run.get("reference"), float)
        if np.isfinite(ref).any():
            handles["leader reference"], = ax.plot(ref[:, 0], ref[:, 1], ls="--", color="0.45", lw=0.8)
        pos = np.asarray(run.get("pose"), float)
        for i, name in enumerate(_names(run.traj)):
            ok = np.isfinite(pos[:, i, 0])
            if not ok.any():
                continue
            xy, c = pos[ok, i, :2], style.robot_colour(i)
            handles[name], = ax.plot(xy[:, 0], xy[:, 1], color=c, lw=1.3, gid=f"path:{run.label}:{name}")
            handles["start"], = ax.plot(*xy[0], ls="none", marker="o", mfc="white", mec=c, ms=6, mew=1.3)
            handles["end"], = ax.plot(*xy[-1], ls="none", marker="s", color=c, ms=5)
            ax.annotate(name, xy[-1], xytext=(4, 4), textcoords="offset points", fontsize=style.FONT_SIZE - 1,
                        color=c, annotation_clip=True)
        style.style_axes(ax, style.X_LABEL, style.Y_LABEL, run.label)
    _same_limits(axes)
    for key in ("start", "end"):  # neutral markers in the legend: the colour names the robot
        if key in handles:
            h = handles.pop(key)
            handles[key] = Line2D([], [], ls="none", marker=h.get_marker(), mfc="white" if key == "start" else "0.3",
                                  mec="0.3", color="0.3", ms=h.get_markersize())
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=min(len(handles), 6),
               fontsize=style.FONT_SIZE, frameon=False)
    return fig


def error_figure(runs: Sequence[Shown], title: str) -> Figure:
    """Per follower: distance error l - l_d [mm] and bearing error ψ - ψ_d [°] (unwrapped, no jump
    at ±180°); the leader's tracking error [mm] in the first row when it has a reference."""
    followers = _followers(runs)
    leader = next((n for r in runs for n, role in zip(_names(r.traj), r.traj["roles"], strict=True)
                   if str(role) == "leader" and np.isfinite(np.asarray(r.traj["tracking_error"], float)).any()), None)
    rows = ([leader] if leader else []) + followers
    fig = style.figure(8.0, 2.2 * max(len(rows), 1) + 0.9)
    fig.suptitle(f"{title}: formation errors", fontsize=style.FONT_SIZE + 2)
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
        for k, run in enumerate(runs):
            names = _names(run.traj)
            if name not in names:
                continue
            i, t, c = names.index(name), run.traj["t"], style.variant_colour(k)
            if name == leader:
                handles[run.label], = ax_l.plot(t, 1e3 * np.asarray(run.get("tracking_error"), float), color=c, lw=1)
                continue
            handles[run.label], = ax_l.plot(t, 1e3 * np.asarray(run.get("distance_error")[:, i], float), color=c, lw=1)
            ax_psi.plot(t, style.unwrap_deg(run.get("bearing_error")[:, i]), color=c, lw=1)
        if name == leader:
            style.style_axes(ax_l, style.T_LABEL, style.TRACKING_ERROR_LABEL, f"{name}: leader tracking error")
        else:
            style.style_axes(ax_l, style.T_LABEL, style.DISTANCE_ERROR_LABEL, f"{name}: distance error")
            style.style_axes(ax_psi, style.T_LABEL, style.BEARING_ERROR_LABEL, f"{name}: bearing error")
    style.variant_legend(fig, list(handles.values()), list(handles))
    return fig


def command_channels(traj: Mapping[str, np.ndarray], i: int) -> tuple[Channel, ...]:
    """The channels of robot i's command: its law's declaration, else those of the command kind."""
    from formation_mj.control.registry import get_controller

    width = _width(traj, i)
    kind = str(traj["command_kind"][i]) if "command_kind" in traj else ""
    try:
        law = get_controller(str(traj["controllers"][i]))
    except (KeyError, IndexError):  # a plugin law not loaded in this process
        return default_channels(kind, width)
    return law.command_channels(kind, width)


def input_figure(runs: Sequence[Shown], title: str) -> Figure:
    """Per robot (rows): each channel of its law's command, then the norm of the delivered wheel
    torques. Each variant is a thin raw trace plus its moving average over `style.SMOOTH_S`, so a
    chattering input does not hide the others; a robot whose inputs are the same in every
    variant is drawn once."""
    names = list(dict.fromkeys(n for r in runs for n in _names(r.traj)))
    columns: dict[str, list[Channel]] = {}
    for name in names:
        chans: dict[str, Channel] = {}
        for r in runs:
            if name in _names(r.traj):
                for ch in command_channels(r.traj, _names(r.traj).index(name)):
                    chans.setdefault(ch.label, ch)
        columns[name] = list(chans.values())
    ncols = max(len(c) for c in columns.values()) + 1 if columns else 1
    fig = style.figure(3.3 * ncols, 2.1 * max(len(names), 1) + 0.9)
    fig.suptitle(f"{title}: control inputs\nthin: raw; bold: {style.SMOOTH_S:g} s moving average",
                 fontsize=style.FONT_SIZE + 2)
    grid = fig.subplots(max(len(names), 1), ncols, squeeze=False, sharex=True)
    handles = {}
    for row, name in enumerate(names):
        axes = grid[row]
        chans = columns[name]
        for ax in axes[len(chans):-1]:
            ax.set_visible(False)
        shown = [(k, r) for k, r in enumerate(runs) if name in _names(r.traj)]
        same = len(shown) > 1 and all(_inputs_equal(shown[0][1], r, name) for _, r in shown[1:])
        for k, run in shown[:1] if same else shown:
            i, t, c = _names(run.traj).index(name), run.traj["t"], style.variant_colour(k)
            cmd = np.asarray(run.get("command")[:, i, :], float)
            for j, ch in enumerate(command_channels(run.traj, i)):
                ax = axes[[x.label for x in chans].index(ch.label)]
                ax.plot(t, cmd[:, j], color=c, lw=0.5, alpha=style.RAW_ALPHA)
                handles.setdefault(run.label, ax.plot(t, style.moving_average(t, cmd[:, j]), color=c, lw=1.3)[0])
            norm = _torque_norm(run.traj, i)
            if norm is not None:
                axes[-1].plot(t, norm, color=c, lw=0.5, alpha=style.RAW_ALPHA)
                axes[-1].plot(t, style.moving_average(t, norm), color=c, lw=1.3)
        law = str(shown[0][1].traj["controllers"][_names(shown[0][1].traj).index(name)]) if same else ""
        note = f"\n({law}, same in every variant)" if same else ""
        for ch, ax in zip(chans, axes, strict=False):
            style.style_axes(ax, style.T_LABEL, ch.label, f"{name}: {ch.name}{note}")
        style.style_axes(axes[-1], style.T_LABEL, style.TORQUE_NORM_LABEL, f"{name}: wheel torque norm")
    style.variant_legend(fig, list(handles.values()), list(handles))
    return fig


def diagnostics_figure(runs: Sequence[Shown], title: str) -> Figure | None:
    """The laws' diagnostic signals (`diag/<robot>/<signal>`: sliding surfaces, observer
    estimates), one axes per signal, with the unit the law declares (`Controller.signal_units`);
    None when no run has any."""
    keys = list(dict.fromkeys(k for r in runs for k in r.traj if k.startswith("diag/")))[:MAX_DIAG_AXES]
    if not keys:
        return None
    ncols = min(4, len(keys))
    fig = style.figure(3.2 * ncols, 2.1 * math.ceil(len(keys) / ncols) + 0.9)
    fig.suptitle(f"{title}: law diagnostics", fontsize=style.FONT_SIZE + 2)
    handles = {}
    for ax, key in zip(_axes(fig, len(keys), ncols, sharex=True), keys, strict=True):
        robot, _, signal = key[len("diag/"):].partition("/")
        laws = []
        for k, run in enumerate(runs):
            if key in run.traj:
                handles.setdefault(run.label, ax.plot(run.get("t"), run.get(key), color=style.variant_colour(k),
                                                      lw=1)[0])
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


def scenario_figures(runs: Sequence[Shown], title: str, obstacles: Sequence[object] = ()) -> dict[str, Figure]:
    """All figures of one scenario by short name: paths, errors, inputs (and diagnostics)."""
    figs = {"paths": path_figure(runs, title, obstacles), "errors": error_figure(runs, title),
            "inputs": input_figure(runs, title)}
    diag = diagnostics_figure(runs, title)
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
    from formation_mj.control.registry import get_controller

    try:
        return get_controller(law).signal_units.get(signal, "–")
    except KeyError:
        return "–"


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
