"""The one look of every figure: sizes, fonts, palette, labels with units, the file formats.

Figures are matplotlib `Figure` objects built without pyplot (no global state) with constrained
layout, so tick labels and titles are never cut. Labels are `quantity [unit]` with Greek symbols
in mathtext. Robots keep their colour from `formation_mj.record.colours` in every figure.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from formation_mj.record.colours import robot_rgb, variant_rgb
from formation_mj.record.files import atomic_write

DPI = 200
FORMATS = ("png", "pdf", "svg")
FONT_SIZE = 9
# Chattering commands: each variant as a thin raw trace plus its moving average over this window.
SMOOTH_S = 0.2
RAW_ALPHA = 0.3

T_LABEL = "$t$ [s]"
X_LABEL, Y_LABEL = "$x$ [m]", "$y$ [m]"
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


def style_axes(ax, xlabel: str, ylabel: str, title: str = "") -> None:
    ax.set_xlabel(xlabel, fontsize=FONT_SIZE)
    ax.set_ylabel(ylabel, fontsize=FONT_SIZE)
    if title:
        ax.set_title(title, fontsize=FONT_SIZE + 1)
    ax.tick_params(labelsize=FONT_SIZE - 1)
    ax.grid(alpha=0.3, lw=0.5)


def variant_legend(fig: Figure, handles: Sequence, labels: Sequence[str]) -> None:
    """One legend for the whole figure, below the axes, so it never covers data."""
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 3), fontsize=FONT_SIZE,
                   frameon=False)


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


def unwrap_deg(angle_rad: np.ndarray) -> np.ndarray:
    """An angle in degrees without jumps at ±180°, NaN samples kept as gaps."""
    a = np.asarray(angle_rad, float)
    out = np.full(a.shape, np.nan)
    ok = np.isfinite(a)
    if ok.any():
        out[ok] = np.degrees(np.unwrap(a[ok]))
    return out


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
    """Write `stem.<format>` for each format, atomically; PNG at `DPI`."""
    stem = Path(stem)
    return [atomic_write(stem.with_name(f"{stem.name}.{fmt}"),
                         lambda f, fmt=fmt: fig.savefig(f, format=fmt, dpi=DPI)) for fmt in formats]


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
