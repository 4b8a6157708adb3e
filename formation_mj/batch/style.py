"""The one look of every figure: sizes, fonts, palette, labels with units, the file formats.

Figures are matplotlib `Figure` objects built without pyplot (no global state) with constrained
layout; `fit_text` then wraps every title to its axes (or the figure) and narrows legends, so no
text is cut at any figure width. Labels are `quantity [unit]` with Greek symbols in mathtext, one
unit per quantity in every figure (lengths of errors in mm, positions in m). Text is 8 pt, titles
9 pt, at every width. Files are journal-ready: PDF with embedded TrueType (Type 42) fonts, SVG
with its text kept as text. Robots keep their colour from `formation_mj.record.colours`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from formation_mj.record.colours import robot_rgb, variant_rgb
from formation_mj.record.files import atomic_write

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

DPI = 200
FORMATS = ("png", "pdf", "svg")
FONT_SIZE = 8  # ticks, labels, legends, annotations [pt]
TITLE_SIZE = 9  # axes titles and the figure title [pt]
# Journal column widths [in]: a single column and a double (full page) width.
WIDTHS = {"single": 3.5, "double": 7.16}
MIN_PANEL_IN = 2.3  # narrowest panel a figure width is divided into
# Type 42: the PDF embeds TrueType fonts (editable, accepted by journals), not Type 3 bitmaps of
# glyphs; SVG keeps text as <text>, not paths.
SAVE_RC: dict[RcKeyType, Any] = {"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none"}
# Chattering commands: each variant as a thin raw trace plus its moving average over this window.
SMOOTH_S = 0.2
RAW_ALPHA = 0.3

T_LABEL = "$t$ [s]"
X_LABEL, Y_LABEL = "$x$ [m]", "$y$ [m]"
# Every length of an error, tracking error, clearance and RMS in figures is in mm (metrics are
# stored in m: `metric_display` scales them); positions stay in m.
LENGTH_UNIT, LENGTH_SCALE = "mm", 1e3
DISTANCE_ERROR_LABEL = "$l - l_d$ [mm]"
BEARING_ERROR_LABEL = r"$\psi - \psi_d$ [°]"
TRACKING_ERROR_LABEL = r"$\|p - p_r\|$ [mm]"
TORQUE_NORM_LABEL = r"$\|\tau\|$ [N·m]"

# Unit of a metric from its name's suffix (docs/batch.md names metrics with their unit).
_METRIC_UNITS = (("_n2m2s", "N²·m²·s"), ("_per_s", "1/s"), ("_rad", "rad"), ("_deg", "°"), ("_mm", "mm"),
                 ("_m", "m"), ("_s", "s"))

robot_colour = robot_rgb
variant_colour = variant_rgb


def figure(width: float, height: float) -> Figure:
    """A figure in inches with constrained layout and the project's font size."""
    fig = Figure(figsize=(width, height), layout="constrained")
    fig.set_dpi(DPI)
    return fig


def parse_width(text: str) -> float:
    """`single` -> 3.5, `double` -> 7.16, or a width in inches (2 to 20).

    Raises:
        ValueError: anything else (the CLI turns it into exit status 2).
    """
    key = text.strip().lower()
    if key in WIDTHS:
        return WIDTHS[key]
    try:
        width = float(key)
    except ValueError:
        width = math.nan
    if not (2.0 <= width <= 20.0):
        raise ValueError(f"figure width {text!r}: expected single (3.5 in), double (7.16 in) or inches from 2 to 20")
    return width


def grid(n: int, ncols: int, panel_w: float, panel_h: float, width: float | None,
         extra_h: float = 0.9) -> tuple[Figure, int, int]:
    """A figure for n panels: `ncols` columns of `panel_w` x `panel_h` in, or, at a given figure
    `width`, as many columns as fit panels of at least `MIN_PANEL_IN` (the panels keep their
    aspect). Returns the figure, rows and columns."""
    ncols = max(1, min(ncols, n))
    if width is not None:
        ncols = max(1, min(ncols, int(width // MIN_PANEL_IN)))
        panel_h *= (width / ncols) / panel_w
        panel_w = width / ncols
    nrows = max(1, math.ceil(n / ncols))
    return figure(panel_w * ncols, panel_h * nrows + extra_h), nrows, ncols


def suptitle(fig: Figure, text: str) -> None:
    fig.suptitle(text, fontsize=TITLE_SIZE)


def style_axes(ax, xlabel: str, ylabel: str, title: str = "") -> None:
    ax.set_xlabel(xlabel, fontsize=FONT_SIZE)
    ax.set_ylabel(ylabel, fontsize=FONT_SIZE)
    if title:
        ax.set_title(title, fontsize=TITLE_SIZE)
    ax.tick_params(labelsize=FONT_SIZE)
    for axis in (ax.xaxis, ax.yaxis):  # the "1e-5" multiplier beside the ticks
        axis.get_offset_text().set_fontsize(FONT_SIZE)
    ax.grid(alpha=0.3, lw=0.5)


def _wrapped(text: str, fits: Callable[[str], bool]) -> str:
    """`text` with line breaks at ", " / " " until every line fits (a word wider than the room stays)."""
    out = []
    for line in text.split("\n"):
        words = re.split(r"(?<=,) |(?<! /) (?!/ )", line)
        current = words[0]
        for w in words[1:]:
            sep = " "
            if fits(current + sep + w):
                current += sep + w
            else:
                out.append(current)
                current = w
        out.append(current)
    return "\n".join(out)


def fit_text(fig: Figure) -> None:
    """Wrap each axes title to its axes' width and the figure title to the figure's, and narrow a
    figure legend to the columns that fit: constrained layout makes room for text but never
    shortens it, so a long title would run off the canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    for _ in range(6):  # the layout moves once texts are wrapped or a legend narrowed: each pass sees the last
        canvas.draw()
        renderer = canvas.get_renderer()
        changed = False
        targets = [(ax.title, ax.get_window_extent(renderer).width) for ax in fig.axes if ax.get_visible()]
        title = getattr(fig, "_suptitle", None)  # matplotlib keeps the figure title there, unexposed
        if title is not None:
            targets.append((title, fig.bbox.width * 0.98))
        for text, room in targets:
            original = text.get_text()
            if not original or text.get_window_extent(renderer).width <= room:
                continue

            def fits(candidate: str, text=text, room=room, renderer=renderer) -> bool:
                text.set_text(candidate)
                return text.get_window_extent(renderer).width <= room

            text.set_text(_wrapped(original, fits))
            changed = True
        for legend in list(fig.legends):
            ncols = int(getattr(legend, "_ncols", 1))
            if ncols > 1 and legend.get_window_extent(renderer).width > fig.bbox.width * 0.98:
                # a legend lays out its columns once, when made: make it again with fewer
                handles, labels = legend.legend_handles, [t.get_text() for t in legend.get_texts()]
                legend.remove()
                figure_legend(fig, handles, labels, ncols - 1)
                changed = True
        if not changed:
            return


def figure_legend(fig: Figure, handles: Sequence, labels: Sequence[str], ncols: int) -> None:
    """One legend for the whole figure, below the axes, so it never covers data."""
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=max(1, min(len(labels), ncols)),
                   fontsize=FONT_SIZE, frameon=False)


def variant_legend(fig: Figure, handles: Sequence, labels: Sequence[str]) -> None:
    """The legend of the compared variants (three columns, fewer where the figure is narrow)."""
    figure_legend(fig, handles, labels, 3)


# Metrics (and parameters) that cannot be negative: their intervals are not drawn below zero.
_NON_NEGATIVE = ("_rms_m", "_rms_rad", "_final_m", "settling_time_s", "_n2m2s", "_fraction", "_per_s")
# Units of scenario keys whose names carry none (docs/scenarios.md).
_KEY_UNITS = {"l_d": "m", "psi_d": "rad", "psi_d_deg": "°", "radius": "m", "speed": "m/s", "mass": "kg"}


def metric_display(key: str) -> tuple[str, float]:
    """Axis label of a metric in figures and the factor from its stored unit: lengths in mm (the
    unit of every error in every figure), others as stored. `f1.position_error_rms_m` ->
    (`f1 position error rms [mm]`, 1000)."""
    label = metric_label(key)
    if metric_unit(key) == "m":
        return label[: -len("[m]")] + f"[{LENGTH_UNIT}]", LENGTH_SCALE
    return label, 1.0


def non_negative(key: str) -> bool:
    """Whether metric `key` is never negative (an RMS, a time, an effort, a fraction)."""
    return key.endswith(_NON_NEGATIVE)


def param_label(path: str) -> str:
    """Axis label of a swept key path: its last name as a symbol, the table it belongs to, and
    its unit where the key declares one (`controllers.l_psi_fl.alpha1` -> `$\\alpha_{1}$
    (l_psi_fl) [–]`, `robots[1].l_d` -> `l_d (robots[1]) [m]`)."""
    head, _, name = path.rpartition(".")
    unit = _KEY_UNITS.get(name, metric_unit(name))
    stem = name
    for suffix, u in _METRIC_UNITS:
        if u == unit and name.endswith(suffix):
            stem = name[: -len(suffix)]
            break
    owner = head.rpartition(".")[2] if head else ""
    return f"{signal_symbol(stem)}" + (f" ({owner})" if owner else "") + f" [{unit}]"


def geometric(values: Sequence[float]) -> bool:
    """Whether positive values are spaced by one ratio (at least 3 of them, ratio ≥ 1.5) or span a
    decade or more: such a sweep is read on a log axis."""
    x = np.unique(np.asarray(values, float))
    if x.size < 2 or not (x > 0).all():
        return False
    ratios = x[1:] / x[:-1]
    return bool(x[-1] / x[0] >= 10 or (x.size >= 3 and ratios.min() >= 1.5 and np.ptp(np.log(ratios)) < 0.05))


def metric_unit(key: str) -> str:
    """`f1.settling_time_s` -> `s`; `–` where the name carries no unit."""
    for suffix, unit in _METRIC_UNITS:
        if key.endswith(suffix):
            return unit
    return "–"


def metric_label(key: str) -> str:
    """`f1.position_error_rms_m` -> `f1 position error rms [m]`."""
    unit = metric_unit(key)
    stem = key
    for suffix, u in _METRIC_UNITS:
        if u == unit and key.endswith(suffix):
            stem = key[: -len(suffix)]
            break
    return f"{stem.replace('.', ' ').replace('_', ' ')} [{unit}]"


_GREEK = re.compile(r"^(alpha|beta|gamma|delta|epsilon|zeta|eta|theta|kappa|lambda|mu|nu|xi|rho|sigma|tau|phi|chi|psi|"
                    r"omega)(\d*|_\w+)$")


def signal_symbol(name: str) -> str:
    """A diagnostic signal's name with a Greek letter as mathtext: `psi` -> `$\\psi$`, `sigma1` ->
    `$\\sigma_{1}$`; other names as they are."""
    m = _GREEK.match(name)
    if not m:
        return name
    sub = m.group(2).removeprefix("_")
    return f"$\\{m.group(1)}" + (f"_{{{sub}}}" if sub else "") + "$"


def wrap_deg(angle_rad: np.ndarray) -> np.ndarray:
    """An angle in degrees wrapped to (-180°, 180°], the stored error's own range; NaN kept."""
    a = np.asarray(angle_rad, float)
    return np.degrees(math.pi - np.mod(math.pi - a, 2 * math.pi))


def break_jumps(y: np.ndarray, jump: float = 180.0) -> np.ndarray:
    """`y` with NaN between samples that differ by more than `jump`, so a wrapped angle crossing
    ±180° is drawn as two ends, not a vertical line across the axes."""
    y = np.asarray(y, float)
    cut = np.nonzero(np.abs(np.diff(y)) > jump)[0]
    return np.insert(y, cut + 1, np.nan) if cut.size else y.copy()


def break_times(t: np.ndarray, y: np.ndarray, jump: float = 180.0) -> tuple[np.ndarray, np.ndarray]:
    """`t`, `y` with a NaN sample inserted at every jump of more than `jump` (see break_jumps)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    cut = np.nonzero(np.abs(np.diff(y)) > jump)[0]
    if not cut.size:
        return t, y
    return np.insert(t, cut + 1, 0.5 * (t[cut] + t[cut + 1])), np.insert(y, cut + 1, np.nan)


MAX_POINTS = 1500  # samples drawn per line: several per pixel column of a page-wide panel at DPI


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most about `max_points` samples of a series for drawing: per bucket of samples its first
    minimum and maximum, in time order, so a chattering signal keeps its envelope (a stride would
    alias it) and a file stays small."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    if len(y) <= max_points:
        return t, y
    m = math.ceil(2 * len(y) / max_points)
    n = len(y) // m * m
    if n == 0:
        return t, y
    yb = np.where(np.isfinite(y[:n]), y[:n], np.nan).reshape(-1, m)
    has = np.isfinite(yb).any(axis=1)
    lo = np.where(has, np.argmin(np.where(np.isfinite(yb), yb, np.inf), axis=1), 0)
    hi = np.where(has, np.argmax(np.where(np.isfinite(yb), yb, -np.inf), axis=1), 0)
    first, second = np.minimum(lo, hi), np.maximum(lo, hi)
    base = np.arange(len(yb)) * m
    idx = np.column_stack([base + first, base + second]).ravel()
    keep_t, keep_y = t[idx], y[idx]
    keep_y[np.repeat(~has, 2)] = np.nan  # an all-NaN bucket stays a gap
    return np.concatenate([keep_t, t[n:]]), np.concatenate([keep_y, y[n:]])


def moving_average(t: np.ndarray, y: np.ndarray, window_s: float = SMOOTH_S) -> np.ndarray:
    """Centred moving average over `window_s` (NaN samples ignored; NaN where the window has none)."""
    y = np.asarray(y, float)
    if len(t) < 2:
        return y.copy()
    dt = float(np.median(np.diff(t)))
    k = max(1, round(window_s / dt) | 1)  # odd, so the window is centred
    k = min(k, len(y) - (1 - len(y) % 2))  # no longer than the series (np.convolve "same" would grow it)
    ok = np.isfinite(y)
    kernel = np.ones(k)
    total = np.convolve(np.where(ok, y, 0.0), kernel, mode="same")
    count = np.convolve(ok.astype(float), kernel, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


def save(fig: Figure, stem: str | Path, formats: Sequence[str] = ("png",)) -> list[Path]:
    """Write `stem.<format>` for each format, atomically; PNG at `DPI`, PDF with TrueType fonts,
    SVG with text as text (`SAVE_RC`). Titles are fitted first (`fit_text`)."""
    stem = Path(stem)
    fit_text(fig)

    def write(f: IO[bytes], fmt: str) -> None:
        with mpl.rc_context(SAVE_RC):
            fig.savefig(f, format=fmt, dpi=DPI, metadata=_METADATA.get(fmt))

    return [atomic_write(stem.with_name(f"{stem.name}.{fmt}"), partial(write, fmt=fmt)) for fmt in formats]


# No creation dates in the files, so two identical batches write identical figures.
_METADATA = {"pdf": {"CreationDate": None}, "svg": {"Date": None}}


def parse_formats(text: str) -> tuple[str, ...]:
    """`png,pdf` -> ('png', 'pdf').

    Raises:
        ValueError: an unknown format (the CLI turns it into exit status 2).
    """
    out = tuple(dict.fromkeys(f.strip().lower() for f in text.split(",") if f.strip()))
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ValueError(f"unknown figure format {', '.join(bad) or repr(text)}: expected a comma-separated list of "
                         f"{', '.join(FORMATS)}")
    return out


def grid_shape(n: int, ncols: int) -> tuple[int, int]:
    return max(1, math.ceil(n / ncols)), max(1, min(ncols, n))
