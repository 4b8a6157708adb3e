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
    """The results columns of the headline metrics that some variant has a finite value of, by
    metric then robot, then the scene-wide ones."""
    present = list(dict.fromkeys(k for v in variants for r in v.rows for k in r if np.isfinite(_number(r.get(k)))))
    keys = [k for m in HEADLINE_METRICS for k in present if k.endswith("." + m) and not k.startswith("formation.")]
    return keys + [k for k in HEADLINE_SCENE if k in present]


def _panels(n: int, width: float, height: float, title: str) -> tuple[Figure, list]:
    ncols = min(3, max(n, 1))
    nrows = math.ceil(max(n, 1) / ncols)
    fig = style.figure(width * ncols, height * nrows + 0.6)
    fig.suptitle(title, fontsize=style.FONT_SIZE + 2)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel().tolist()
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig, axes[:n]


def seeds_figure(variants: Sequence[Variant], keys: Sequence[str], title: str) -> Figure:
    """One panel per metric: each variant's seeds as points over a box, its mean (◆) and the 95 %
    t-interval of the mean (bar; none below 3 seeds)."""
    n_seeds = max((len(v.rows) for v in variants), default=0)
    fig, axes = _panels(len(keys), 3.4, 2.9, f"{title}: distribution over {n_seeds} seed(s)\n"
                                              f"◆ mean, bar {LEVEL:.0%} t-interval of the mean")
    pos = np.arange(len(variants))
    for ax, key in zip(axes, keys, strict=True):
        data = [values(v, key) for v in variants]
        filled = [k for k, d in enumerate(data) if d.size]
        if filled:
            ax.boxplot([data[k] for k in filled], positions=pos[filled], widths=0.5, showfliers=False,
                       medianprops={"color": "0.3"}, boxprops={"color": "0.6"}, whiskerprops={"color": "0.6"},
                       capprops={"color": "0.6"})
        for k, d in enumerate(data):
            c = style.variant_colour(k)
            if d.size:
                spread = np.linspace(-0.15, 0.15, d.size) if d.size > 1 else np.zeros(1)
                ax.plot(k + spread, d, ls="none", marker="o", ms=3, color=c, alpha=0.7, gid=f"seeds:{variants[k].label}")
            mean, _, lo, hi = t_interval(d, LEVEL)
            if np.isfinite(mean):
                ax.plot([k + 0.3], [mean], marker="D", ms=5, color=c, gid=f"mean:{variants[k].label}")
            if np.isfinite(lo):
                ax.errorbar([k + 0.3], [mean], yerr=[[mean - lo], [hi - mean]], color=c, capsize=3, lw=1.2)
        ax.set_xticks(pos, [v.label for v in variants], rotation=20 if len(variants) > 2 else 0, ha="right"
                      if len(variants) > 2 else "center")
        ax.set_xlim(-0.6, len(variants) - 0.4)
        style.style_axes(ax, "variant", style.metric_label(key))
    return fig


def numeric_params(variants: Sequence[Variant]) -> list[str]:
    """Swept parameters whose values are all numbers and that take at least two values."""
    keys = list(dict.fromkeys(k for v in variants for k in v.params))
    return [k for k in keys if len({_number(v.params.get(k)) for v in variants}) > 1
            and all(np.isfinite(_number(v.params.get(k))) for v in variants)]


def sweep_figure(variants: Sequence[Variant], keys: Sequence[str], param: str, title: str) -> Figure:
    """One panel per metric against `param`: the mean over seeds (line), its 95 % t-interval
    (band) and each seed (dots); one series per combination of the other swept values and laws."""
    series: dict[str, list[Variant]] = {}
    for v in variants:
        rest = ", ".join(p for p in v.label.split(", ") if not p.startswith(f"{param}="))
        series.setdefault(rest, []).append(v)
    fig, axes = _panels(len(keys), 3.6, 2.9, f"{title}: metrics against {param}\nline mean, band {LEVEL:.0%} "
                                              "t-interval of the mean, dots seeds")
    handles = {}
    for ax, key in zip(axes, keys, strict=True):
        for k, (name, members) in enumerate(series.items()):
            members = sorted(members, key=lambda v: _number(v.params[param]))
            x = np.array([_number(v.params[param]) for v in members])
            stats = np.array([t_interval(values(v, key), LEVEL) for v in members]).reshape(len(members), 4)
            c = style.variant_colour(k)
            line, = ax.plot(x, stats[:, 0], color=c, marker="o", ms=3, lw=1.3, gid=f"mean:{name}")
            handles[name or "all runs"] = line
            ax.fill_between(x, stats[:, 2], stats[:, 3], color=c, alpha=0.2, lw=0, gid=f"band:{name}")
            for xv, v in zip(x, members, strict=True):
                d = values(v, key)
                ax.plot(np.full(d.size, xv), d, ls="none", marker=".", ms=3, color=c, alpha=0.5)
        # a key path carries a unit only where its name does (`duration_s`); gains stay bare
        xlabel = param if style.metric_unit(param) == "–" else f"{param} [{style.metric_unit(param)}]"
        style.style_axes(ax, xlabel, style.metric_label(key))
    style.variant_legend(fig, list(handles.values()), list(handles))
    return fig
