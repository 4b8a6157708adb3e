"""Figures over seeds and sweeps: per headline metric, its distribution per variant (box and
strip plot, the mean and its 95 % Student-t interval) and, for a sweep, the metric against each
numeric parameter with the interval as a band."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullLocator

from formation_mj.batch import style
from formation_mj.stats import t_interval

# Metrics shown per robot (the results.csv column is `<robot>.<metric>`), then scene-wide ones.
HEADLINE_METRICS = ("position_error_rms_m", "settling_time_s", "tracking_error_rms_m", "control_effort_n2m2s")
HEADLINE_SCENE = ("min_clearance_m",)  # the footprint clearance (docs/safety.md)
LEVEL = 0.95


@dataclass(frozen=True)
class Variant:
    """The ok rows of one compared variant over its seeds; `params`: its swept values."""

    label: str
    rows: Sequence[Mapping[str, Any]]
    params: Mapping[str, Any]


def _number(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return math.nan
    return float(v)


def values(variant: Variant, key: str) -> np.ndarray:
    """The finite values of `key` over the variant's seeds."""
    x = np.array([_number(r.get(key)) for r in variant.rows], float)
    return x[np.isfinite(x)]


def headline_keys(variants: Sequence[Variant]) -> list[str]:
    """The results columns of the headline metrics that some variant has a finite value of (a
    settling time: that some run has the column), by metric then robot, then the scene-wide ones."""
    # a settling time no run reached is a result too (every run never settled): its panel stays
    present = list(dict.fromkeys(k for v in variants for r in v.rows for k in r
                                 if np.isfinite(_number(r.get(k))) or k.endswith(".settling_time_s")))
    keys = [k for m in HEADLINE_METRICS for k in present if k.endswith("." + m) and not k.startswith("formation.")]
    return keys + [k for k in HEADLINE_SCENE if k in present]


def counted(variant: Variant, key: str) -> tuple[int, int]:
    """(runs with a value of `key`, ok runs): a settling time is missing where the run never settled."""
    return values(variant, key).size, len(variant.rows)


def count_text(key: str, k: int, n: int) -> str:
    """`2/3 settled` for a settling time, `2/3 defined` for another metric."""
    return f"{k}/{n} " + ("settled" if key.endswith("settling_time_s") else "defined")


def _panels(n: int, width: float, height: float, title: str, fig_width: float | None) -> tuple[Figure, list]:
    fig, nrows, ncols = style.grid(max(n, 1), 3, width, height, fig_width, extra_h=0.8)
    style.suptitle(fig, title)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel().tolist()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def _interval(d: np.ndarray, key: str) -> tuple[float, float, float]:
    """Mean and its t-interval; the interval of a quantity that cannot be negative stops at 0."""
    mean, _, lo, hi = t_interval(d, LEVEL)
    return mean, (max(lo, 0.0) if style.non_negative(key) and np.isfinite(lo) else lo), hi


def _missing_marks(ax, x: float, missing: int, colour: Any, gid: str) -> None:
    """Runs without a value (never settled) as open triangles at the top edge of the axes."""
    if missing:
        spread = np.linspace(-0.15, 0.15, missing) if missing > 1 else np.zeros(1)
        ax.plot(x + spread, np.ones(missing), ls="none", marker="^", mfc="white", mec=colour, ms=4, clip_on=False,
                transform=ax.get_xaxis_transform(), gid=gid)


SEEDS_KEY = ("◆ mean, bar {level:.0%} t-interval of the mean (only where every run has a value)\n"
             "△ a run without a value (never settled)")


def seeds_figure(variants: Sequence[Variant], keys: Sequence[str], title: str, width: float | None = None) -> Figure:
    """One panel per metric: each variant's seeds as points over a box, its mean (◆) and the 95 %
    t-interval of the mean (bar; none below 3 seeds). Each tick says how many of the variant's
    runs have a value (`2/3 settled`), the colour which variant (legend); where some have none,
    the runs without are open triangles at the top and no box, mean or interval is drawn: a mean
    of the runs that settled would rank a law by its luckiest seeds."""
    n_seeds = max((len(v.rows) for v in variants), default=0)
    fig, axes = _panels(len(keys), 3.4, 3.0, f"{title}: distribution over {n_seeds} seed(s)\n"
                        + SEEDS_KEY.format(level=LEVEL), width)
    pos = np.arange(len(variants))
    for ax, key in zip(axes, keys, strict=True):
        ax.set_gid(f"axes:{key}")
        label, scale = style.metric_display(key)
        data = [scale * values(v, key) for v in variants]
        counts = [counted(v, key) for v in variants]
        full = [k for k, d in enumerate(data) if d.size and counts[k][0] == counts[k][1]]
        if full:
            ax.boxplot([data[k] for k in full], positions=pos[full], widths=0.5, showfliers=False,
                       medianprops={"color": "0.3"}, boxprops={"color": "0.6"}, whiskerprops={"color": "0.6"},
                       capprops={"color": "0.6"})
        for k, d in enumerate(data):
            c, name = style.variant_colour(k), variants[k].label
            if d.size:
                spread = np.linspace(-0.15, 0.15, d.size) if d.size > 1 else np.zeros(1)
                ax.plot(k + spread, d, ls="none", marker="o", ms=3, color=c, alpha=0.7, gid=f"seeds:{name}")
            _missing_marks(ax, k, counts[k][1] - counts[k][0], c, f"missing:{name}")
            if k not in full:
                continue
            mean, lo, hi = _interval(d, key)
            ax.plot([k + 0.3], [mean], marker="D", ms=5, color=c, gid=f"mean:{name}")
            if np.isfinite(lo):
                ax.errorbar([k + 0.3], [mean], yerr=[[mean - lo], [hi - mean]], color=c, capsize=3, lw=1.2)
        # the tick says how many runs have a value; the colour (legend) says which variant
        ticks = [count_text(key, *counts[k]).replace(" ", "\n") for k in range(len(variants))]
        ax.set_xticks(pos, ticks)
        ax.set_xlim(-0.6, len(variants) - 0.4)
        if style.non_negative(key) and any(d.size for d in data):
            ax.set_ylim(bottom=0.0)
        style.style_axes(ax, "runs with a value, per variant", label)
    handles = [Line2D([], [], ls="none", marker="D", ms=5, color=style.variant_colour(k)) for k in range(len(variants))]
    style.variant_legend(fig, handles, [v.label for v in variants])
    return fig


def numeric_params(variants: Sequence[Variant]) -> list[str]:
    """Swept parameters whose values are all numbers and that take at least two values."""
    keys = list(dict.fromkeys(k for v in variants for k in v.params))
    return [k for k in keys if len({_number(v.params.get(k)) for v in variants}) > 1
            and all(np.isfinite(_number(v.params.get(k))) for v in variants)]


def sweep_figure(variants: Sequence[Variant], keys: Sequence[str], param: str, title: str,
                 width: float | None = None) -> Figure:
    """One panel per metric against `param` (named with its unit, on a log axis when its values
    are geometric): the mean over seeds (line), its 95 % t-interval (band) and each seed (dots);
    one series per combination of the other swept values and laws. A point where some run has no
    value (never settled) has no mean: its runs without are open triangles at the top and the
    count (`1/3`) is written there."""
    series: dict[str, list[Variant]] = {}
    for v in variants:
        rest = ", ".join(p for p in v.label.split(", ") if not p.startswith(f"{param}="))
        series.setdefault(rest, []).append(v)
    xlabel = style.param_label(param)
    fig, axes = _panels(len(keys), 3.6, 2.9, f"{title}: metrics against {xlabel}\nline mean, band {LEVEL:.0%} "
                        "t-interval of the mean, dots seeds, △ a run without a value (no mean drawn there)", width)
    xs = [_number(v.params[param]) for v in variants]
    handles = {}
    for ax, key in zip(axes, keys, strict=True):
        ax.set_gid(f"axes:{key}")
        label, scale = style.metric_display(key)
        for k, (name, members) in enumerate(series.items()):
            members = sorted(members, key=lambda v: _number(v.params[param]))
            x = np.array([_number(v.params[param]) for v in members])
            stats = np.full((len(members), 3), np.nan)
            c = style.variant_colour(k)
            for j, v in enumerate(members):
                d = scale * values(v, key)
                have, runs = counted(v, key)
                ax.plot(np.full(d.size, x[j]), d, ls="none", marker=".", ms=3, color=c, alpha=0.5)
                if have == runs and runs:
                    stats[j] = _interval(d, key)
                else:
                    _missing_marks(ax, x[j], runs - have, c, f"missing:{name}:{x[j]:g}")
                    ax.annotate(f"{have}/{runs}", (x[j], 1.0), xycoords=ax.get_xaxis_transform(), xytext=(0, -9),
                                textcoords="offset points", ha="center", fontsize=style.FONT_SIZE, color=c)
            line, = ax.plot(x, stats[:, 0], color=c, marker="o", ms=3, lw=1.3, gid=f"mean:{name}")
            handles[name or "all runs"] = line
            ax.fill_between(x, stats[:, 1], stats[:, 2], color=c, alpha=0.2, lw=0, gid=f"band:{name}")
        if style.geometric(xs):
            ax.set_xscale("log")
            ticks = sorted(set(xs))  # the swept values themselves, not powers of ten
            ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
            ax.xaxis.set_minor_locator(NullLocator())
        if style.non_negative(key):
            ax.set_ylim(bottom=0.0)
        style.style_axes(ax, xlabel, label)
    style.variant_legend(fig, list(handles.values()), list(handles))
    return fig
