"""Figures a paper can use: every file in every requested format; axis labels carry the unit of
their quantity; legends name the laws; no text leaves the figure; angles without wrap jumps;
command channels from the law's declaration; distributions and sweep bands from t_interval."""

import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text

from formation_mj.batch import figures, spread, style
from formation_mj.cli import main
from formation_mj.control.base import Controller
from formation_mj.control.channels import Channel, default_channels
from formation_mj.record.files import read_npz
from formation_mj.stats import t_interval

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = str(ROOT / "scenarios" / "triangle_line.toml")
LAWS = ("l_psi_fl", "apf")
SEEDS = 3
# unit expected in the label of each quantity the figures draw
UNIT_OF = {
    style.T_LABEL: "s", style.X_LABEL: "m", style.Y_LABEL: "m", style.DISTANCE_ERROR_LABEL: "mm",
    style.BEARING_ERROR_LABEL: "°", style.TRACKING_ERROR_LABEL: "mm", style.TORQUE_NORM_LABEL: "N·m",
    "$v$ [m/s]": "m/s", r"$\omega$ [rad/s]": "rad/s",
}


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    out = tmp_path_factory.mktemp("figs") / "cmp"
    status = main(["compare", SCENARIO, "--controllers", f"follower={','.join(LAWS)}", "--seeds", str(SEEDS),
                   "--duration", "0.3", "--jobs", "1", "--out", str(out), "--quiet", "--figure-format", "png,pdf,svg"])
    assert status == 0
    runs = sorted((out / "runs").iterdir())
    shown = {}
    for run in runs:
        traj = read_npz(run / "trajectory.npz")
        law = str(traj["controllers"][1])
        shown.setdefault(law, figures.Shown(f"kanayama / {law}", traj))
    return out, [shown[law] for law in LAWS]


def unit(label: str) -> str:
    assert label.endswith("]") and " [" in label, f"no unit in {label!r}"
    return label[label.rindex("[") + 1:-1]


def text_outside(fig: Figure) -> list[str]:
    """Texts drawn outside the figure (1 px tolerance): every visible text by its rendered box, and
    the tick labels, of which matplotlib draws only those in view, through the figure's tight box."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    box = fig.bbox
    ticks = {id(t) for ax in fig.axes for axis in (ax.xaxis, ax.yaxis)
             for t in axis.get_ticklabels(which="both")}
    bad = []
    for t in fig.findobj(Text):
        if id(t) in ticks or not t.get_visible() or not t.get_text().strip() or \
                (t.axes is not None and not t.axes.get_visible()):
            continue
        b = t.get_window_extent(renderer)
        if b.x0 < box.x0 - 1 or b.y0 < box.y0 - 1 or b.x1 > box.x1 + 1 or b.y1 > box.y1 + 1:
            bad.append(t.get_text())
    tight, tol = fig.get_tightbbox(renderer), 1 / fig.dpi  # inches
    full = fig.bbox_inches
    if tight.x0 < full.x0 - tol or tight.y0 < full.y0 - tol or tight.x1 > full.x1 + tol or tight.y1 > full.y1 + tol:
        bad.append("<drawn artists beyond the figure>")
    return bad


def test_every_figure_in_every_format(batch):
    out, _ = batch
    magic = {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml"}
    for kind in ("paths", "errors", "inputs", "diagnostics", "seeds"):
        for fmt, head in magic.items():
            path = out / "figures" / f"triangle_line_{kind}.{fmt}"
            assert path.is_file() and path.read_bytes().startswith(head), path
    report = (out / "report.md").read_text()
    assert "figures/triangle_line_seeds.png" in report and "figures/triangle_line_inputs.svg" in report
    with pytest.raises(ValueError, match="expected a comma-separated list"):
        style.parse_formats("png,jpeg")


def test_png_is_200_dpi(batch):
    from PIL import Image

    out, _ = batch
    with Image.open(out / "figures" / "triangle_line_errors.png") as im:
        assert round(im.info["dpi"][0]) == style.DPI == 200


def test_labels_carry_their_units_and_legends_name_the_laws(batch):
    _, shown = batch
    figs = figures.scenario_figures(shown, "triangle_line")
    checked = 0
    for name in ("errors", "inputs", "paths"):
        for ax in figs[name].axes:
            if not ax.get_visible():
                continue
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                assert unit(label) == UNIT_OF[label], (name, label)
                checked += 1
    assert checked > 20
    for name in ("errors", "inputs", "diagnostics"):
        legend = [t.get_text() for t in figs[name].legends[0].get_texts()]
        assert legend == [s.label for s in shown] and all(law in legend[k] for k, law in enumerate(LAWS))
    paths_legend = [t.get_text() for t in figs["paths"].legends[0].get_texts()]
    assert {"leader", "f1", "f2", "start", "end"} <= set(paths_legend)
    assert [ax.get_title() for ax in figs["paths"].axes] == [s.label for s in shown]
    diag = [ax for ax in figs["diagnostics"].axes if ax.get_title().startswith("f1: l ")]
    assert unit(diag[0].get_ylabel()) == "m"  # l_psi_fl declares its signal units


def test_no_text_outside_the_figure(batch):
    _, shown = batch
    for name, fig in figures.scenario_figures(shown, "triangle_line").items():
        assert text_outside(fig) == [], name
    fig = Figure(figsize=(3, 2))
    fig.add_subplot().text(1.4, 0.5, "off the edge", transform=fig.axes[0].transAxes)
    assert text_outside(fig) == ["off the edge", "<drawn artists beyond the figure>"]  # the check finds a cut text


def test_followers_paths_start_and_end_where_the_robots_do(batch):
    _, shown = batch
    fig = figures.path_figure(shown, "t")
    for ax, run in zip(fig.axes, shown, strict=True):
        pose = run.get("pose")
        for i, name in enumerate(["leader", "f1", "f2"]):
            (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"path:{run.label}:{name}"]
            np.testing.assert_allclose(line.get_xydata()[[0, -1]], pose[[0, -1], i, :2])
            assert line.get_color() == style.robot_colour(i)


def test_bearing_error_has_no_jump_at_the_wrap():
    t = np.linspace(0, 1, 101)
    psi = np.angle(np.exp(1j * (math.pi - 0.2 + 0.4 * t)))  # crosses +180° and wraps to -180°
    raw = np.degrees(psi)
    assert np.max(np.abs(np.diff(raw))) > 300  # the wrapped signal jumps
    smooth = style.unwrap_deg(psi)
    assert np.max(np.abs(np.diff(smooth))) < 1.0
    psi[50] = np.nan
    assert np.isnan(style.unwrap_deg(psi)[50]) and np.isfinite(style.unwrap_deg(psi)[51])


def test_greek_signal_names_become_symbols():
    assert style.signal_symbol("psi") == r"$\psi$" and style.signal_symbol("sigma1") == r"$\sigma_{1}$"
    assert style.signal_symbol("beta_w_rate") == r"$\beta_{w_rate}$" and style.signal_symbol("e1") == "e1"
    assert style.signal_symbol("tau") == r"$\tau$" and style.signal_symbol("taux") == "taux"


def test_moving_average_shows_the_mean_of_a_chattering_input():
    t = np.arange(200) * 0.01
    chatter = 1.0 + np.where(np.arange(200) % 2, 0.5, -0.5)
    avg = style.moving_average(t, chatter)
    assert avg.shape == chatter.shape
    assert np.allclose(avg[20:-20], 1.0, atol=0.03) and not np.allclose(chatter[20:-20], 1.0, atol=0.03)
    assert style.moving_average(t[:3], chatter[:3]).shape == (3,)


def test_command_channels_come_from_the_law():
    assert [c.label for c in default_channels("acceleration", 2)] == ["$a$ [m/s²]", r"$\beta$ [rad/s²]"]
    assert default_channels("wrench", 3)[0].label == "$F_x$ [N]"
    assert [c.unit for c in default_channels("wheel_torque", 4)] == ["N·m"] * 4

    class Declared(Controller):
        channels = (Channel("v_r", "m/s", "wheel rim speed"), Channel(r"\kappa", "1/m", "curvature"))

    assert [c.label for c in Declared.command_channels("velocity", 2)] == ["$v_r$ [m/s]", r"$\kappa$ [1/m]"]
    assert Declared.command_channels("velocity", 3) == default_channels("velocity", 3)  # other width: the kind's
    assert Controller.command_channels("velocity", 2)[1].label == r"$\omega$ [rad/s]"


def _variants():
    rows = {a: [{"f1.position_error_rms_m": a * 0.1 + d, "leader.tracking_error_rms_m": 0.01} for d in (0.0, 0.01, 0.05)]
            for a in (1.0, 2.0, 4.0)}
    return [spread.Variant(f"controllers.l_psi_fl.alpha1={a}", rows[a], {"controllers.l_psi_fl.alpha1": a})
            for a in (4.0, 1.0, 2.0)]


def test_seeds_figure_marks_mean_and_interval():
    variants = _variants()
    keys = spread.headline_keys(variants)
    assert keys == ["f1.position_error_rms_m", "leader.tracking_error_rms_m"]
    fig = spread.seeds_figure(variants, keys, "t")
    ax = fig.axes[0]
    assert unit(ax.get_ylabel()) == "m"
    for v in variants:
        (mean,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"mean:{v.label}"]
        assert mean.get_ydata()[0] == pytest.approx(t_interval(spread.values(v, keys[0]))[0])
        (pts,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"seeds:{v.label}"]
        assert sorted(pts.get_ydata()) == sorted(spread.values(v, keys[0]))
    assert text_outside(fig) == []


def test_sweep_figure_draws_the_interval_band():
    variants = _variants()
    assert spread.numeric_params(variants) == ["controllers.l_psi_fl.alpha1"]
    fig = spread.sweep_figure(variants, spread.headline_keys(variants), "controllers.l_psi_fl.alpha1", "t")
    ax = fig.axes[0]
    (line,) = [ln for ln in ax.get_lines() if (ln.get_gid() or "").startswith("mean:")]
    assert list(line.get_xdata()) == [1.0, 2.0, 4.0]
    (band,) = [c for c in ax.collections if (c.get_gid() or "").startswith("band:")]
    ys = band.get_paths()[0].vertices[:, 1]
    lo, hi = t_interval(spread.values(variants[1], "f1.position_error_rms_m"))[2:]
    assert min(ys) == pytest.approx(lo) and hi <= max(ys) + 1e-12
    assert text_outside(fig) == []
