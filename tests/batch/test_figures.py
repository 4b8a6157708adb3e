"""Figures a paper can use: every file in every requested format; axis labels carry the unit of
their quantity; legends name the laws; no text leaves the figure; angles wrapped as stored;
command channels from the law's declaration; distributions and sweep bands from t_interval.
The journal checks read the saved files: fonts in the PDF, text elements and sizes in the SVG, the
drawn pixels at the PNG's border, the seeds drawn (SVG groups by id)."""

import math
import re
import xml.etree.ElementTree as ET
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
# three laws that share their diagnostic signals: the titles list all three (long titles)
SMC_LAWS = ("ndob_smc", "sole_smc", "defoort_2smc")
SVG = "{http://www.w3.org/2000/svg}"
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
    return out, _shown(out, LAWS)


def _shown(out: Path, laws) -> list:
    trajs = {}
    for run in sorted((out / "runs").iterdir()):
        traj = read_npz(run / "trajectory.npz")
        trajs.setdefault(str(traj["controllers"][1]), []).append(traj)
    return [figures.Shown(f"kanayama / {law}", tuple(trajs[law])) for law in laws]


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    """Three laws with long shared diagnostic titles, at a journal's single-column width."""
    out = tmp_path_factory.mktemp("single") / "cmp"
    status = main(["compare", SCENARIO, "--controllers", f"follower={','.join(SMC_LAWS)}", "--seeds", "2",
                   "--duration", "0.2", "--jobs", "1", "--out", str(out), "--quiet", "--figure-format", "png,svg",
                   "--figure-width", "single"])
    assert status == 0
    return out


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
    for fig in figs.values():
        style.fit_text(fig)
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


def test_bearing_error_is_wrapped_and_drawn_without_a_line_across():
    t = np.linspace(0, 1, 101)
    psi = np.angle(np.exp(1j * (math.pi - 0.2 + 0.4 * t)))  # crosses +180° and wraps to -180°
    deg = style.wrap_deg(psi + 2 * math.pi)  # an unwrapped input comes back to the stored range
    assert np.allclose(deg, np.degrees(psi)) and deg.max() <= 180.0 and deg.min() > -180.0
    assert style.wrap_deg(np.array([math.pi]))[0] == 180.0 and style.wrap_deg(np.array([-math.pi]))[0] == 180.0
    _, yy = style.break_times(t, deg)
    assert np.isnan(yy).sum() == 1 and np.nanmax(np.abs(np.diff(yy[np.isfinite(yy)][:49]))) < 1.0
    psi[50] = np.nan
    assert np.isnan(style.wrap_deg(psi)[50]) and np.isfinite(style.wrap_deg(psi)[51])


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
    assert unit(ax.get_ylabel()) == "mm"  # stored in m, drawn in the unit of every error figure
    for v in variants:
        (mean,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"mean:{v.label}"]
        assert mean.get_ydata()[0] == pytest.approx(1e3 * t_interval(spread.values(v, keys[0]))[0])
        (pts,) = [ln for ln in ax.get_lines() if ln.get_gid() == f"seeds:{v.label}"]
        assert sorted(pts.get_ydata()) == pytest.approx(sorted(1e3 * spread.values(v, keys[0])))
    style.fit_text(fig)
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
    lo, hi = 1e3 * np.array(t_interval(spread.values(variants[1], "f1.position_error_rms_m"))[2:])
    assert min(ys) == pytest.approx(max(lo, 0.0)) and hi <= max(ys) + 1e-9  # an RMS: not below zero
    style.fit_text(fig)
    assert text_outside(fig) == []


# ---- journal files, read back from what was saved -------------------------------------------------

def _svg_texts(path: Path) -> list[ET.Element]:
    return list(ET.parse(path).getroot().iter(f"{SVG}text"))


def _text_of(el: ET.Element) -> str:
    """A text element's string (mathtext is one <tspan> per glyph)."""
    spans = [e.text or "" for e in el.iter(f"{SVG}tspan")]
    return "".join(spans) if spans else (el.text or "")


def _font_size(el: ET.Element) -> float:
    """A text's size in pt (SVG px at 72 per inch); of mathtext, its base size (sub- and
    superscripts are smaller by design)."""
    sizes = [float(m) for e in el.iter() for m in re.findall(r"font-size:\s*([\d.]+)px", e.get("style", ""))]
    assert sizes, el.attrib
    return max(sizes)


def _group(path: Path, gid: str) -> ET.Element:
    found = [g for g in ET.parse(path).getroot().iter(f"{SVG}g") if g.get("id") == gid]
    assert len(found) == 1, (gid, len(found))
    return found[0]


def _tick_values(group: ET.Element, axis: str) -> list[float]:
    """Numbers of the tick labels of one axes group of a saved SVG (text kept as text)."""
    out = []
    for g in group.iter(f"{SVG}g"):
        if (g.get("id") or "").startswith(f"{axis}tick_"):
            for el in g.iter(f"{SVG}text"):
                out.append(float(_text_of(el).replace("\u2212", "-")))
    return out


def _border_ink(png: Path, ring: int = 2) -> int:
    """Pixels drawn (not the white background) in the outermost `ring` pixels of a saved PNG: a
    text cut by the canvas edge leaves ink there; constrained layout keeps a margin otherwise."""
    from PIL import Image

    with Image.open(png) as im:
        a = np.asarray(im.convert("RGB"), int)
    edge = np.concatenate([a[:ring].reshape(-1, 3), a[-ring:].reshape(-1, 3), a[:, :ring].reshape(-1, 3),
                           a[:, -ring:].reshape(-1, 3)])
    return int(np.sum(np.any(edge < 235, axis=1)))


def test_pdf_embeds_truetype_fonts_and_svg_keeps_text(batch):
    out, _ = batch
    for kind in ("paths", "errors", "inputs", "diagnostics", "seeds"):
        pdf = (out / "figures" / f"triangle_line_{kind}.pdf").read_bytes()
        assert b"/Type3" not in pdf, kind  # matplotlib's default: glyphs as Type 3 procedures
        assert b"/FontFile2" in pdf and (b"/TrueType" in pdf or b"/CIDFontType2" in pdf), kind
        svg = out / "figures" / f"triangle_line_{kind}.svg"
        texts = [_text_of(t) for t in _svg_texts(svg)]
        assert len(texts) > 10 and any("[s]" in t or "variant" in t for t in texts), kind
        assert b"CreationDate" not in pdf


def test_time_series_figures_draw_every_seed_and_say_so(batch):
    out, shown = batch
    svg = out / "figures" / "triangle_line_errors.svg"
    for run in shown:
        for quantity in ("distance", "bearing"):
            ids = {g.get("id") for g in ET.parse(svg).getroot().iter(f"{SVG}g")}
            drawn = {s for s in range(10) if f"seed:{run.label}:f1:{quantity}:{s}" in ids}
            assert drawn == set(range(SEEDS)), (run.label, quantity, drawn)
            assert f"median:{run.label}:f1:{quantity}" in ids
    for kind in ("errors", "inputs", "diagnostics", "paths"):
        title = " ".join(_text_of(t) for t in _svg_texts(out / "figures" / f"triangle_line_{kind}.svg"))
        assert f"{SEEDS} seeds per variant" in title, kind
    ids = {g.get("id") for g in ET.parse(out / "figures" / "triangle_line_inputs.svg").getroot().iter(f"{SVG}g")}
    assert {f"seed:{shown[0].label}:f1:0:{s}" for s in range(SEEDS)} <= ids


def test_saved_bearing_axis_stays_within_plus_minus_180(batch, tmp_path):
    _, shown = batch
    traj = dict(shown[0].traj)
    n = len(traj["t"])
    stored = np.array(traj["bearing_error"], float)
    # the stored error is wrapped; here it turns once round, as an error of a follower circling does
    stored[:, 1] = np.angle(np.exp(1j * np.linspace(0.5, 0.5 - 2 * math.pi + 0.2, n)))
    traj["bearing_error"] = stored
    fig = figures.error_figure([figures.Shown("x / y", traj)], "wrap")
    (svg,) = style.save(fig, tmp_path / "errors", ("svg",))
    ticks = _tick_values(_group(svg, "axes:f1:bearing"), "y")
    assert ticks and max(ticks) <= 180 and min(ticks) >= -180, ticks  # unwrapped: down to -360


def test_no_title_is_cut_at_a_journal_width(single):
    figs = sorted((single / "figures").glob("*.png"))
    assert {p.stem.rsplit("_", 1)[1] for p in figs} >= {"paths", "errors", "inputs", "diagnostics", "seeds"}
    for png in figs:
        assert _border_ink(png) == 0, png.name
    shown = _shown(single, SMC_LAWS)
    for name, fig in figures.scenario_figures(shown, "triangle_line", width=3.5).items():
        style.fit_text(fig)
        assert text_outside(fig) == [], name
    (png,) = style.save(Figure(figsize=(2, 1)), single / "blank", ("png",))
    assert _border_ink(png) == 0
    cut = Figure(figsize=(2, 1))
    cut.suptitle("a title much wider than its figure, as a list of three laws is")
    (png,) = style.save(cut, single / "cut", ("png",))
    assert _border_ink(png) == 0  # fitted: wrapped onto lines that fit
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    cut = Figure(figsize=(2, 1))
    cut.suptitle("a title much wider than its figure, as a list of three laws is")
    FigureCanvasAgg(cut).print_png(single / "raw.png")
    assert _border_ink(single / "raw.png") > 0  # unfitted, the border check sees the cut text


def test_figure_width_sets_the_width_and_text_is_8_to_9_pt(single):
    for svg in sorted((single / "figures").glob("*.svg")):
        root = ET.parse(svg).getroot()
        assert root.get("width") == f"{3.5 * 72:g}pt", (svg.name, root.get("width"))
        sizes = {_font_size(t) for t in _svg_texts(svg)}
        assert sizes and min(sizes) >= 8 and max(sizes) <= 9, (svg.name, sizes)
    assert style.parse_width("double") == 7.16 and style.parse_width("5") == 5.0
    with pytest.raises(ValueError, match="single"):
        style.parse_width("wide")
    assert main(["compare", SCENARIO, "--figure-width", "0.1", "--out", str(single / "x")]) == 2


def test_lengths_in_mm_everywhere_and_intervals_of_non_negative_metrics_not_below_zero(tmp_path):
    rows = [{"f1.position_error_rms_m": v, "f1.settling_time_s": 1.0, "min_clearance_m": 0.2}
            for v in (0.001, 0.002, 0.08)]  # the t-interval of the mean reaches below zero
    variants = [spread.Variant("a / b", rows, {})]
    lo = t_interval(spread.values(variants[0], "f1.position_error_rms_m"))[2]
    assert lo < 0
    fig = spread.seeds_figure(variants, spread.headline_keys(variants), "u")
    (svg,) = style.save(fig, tmp_path / "seeds", ("svg",))
    texts = [_text_of(t) for t in _svg_texts(svg)]
    assert "f1 position error rms [mm]" in texts and "min clearance [mm]" in texts
    assert not any(t.endswith("[m]") for t in texts)
    assert min(_tick_values(_group(svg, "axes:f1.position_error_rms_m"), "y")) >= 0
    assert max(_tick_values(_group(svg, "axes:f1.position_error_rms_m"), "y")) >= 80  # in mm


def test_settling_counts_beside_every_statistic_and_no_mean_of_a_subset(tmp_path):
    from formation_mj.batch.report import VariantRuns, results_markdown

    settled = {"lucky": [1.2, None, None], "steady": [3.0, 3.5, 2.8]}
    variants = [spread.Variant(name, [{"f1.settling_time_s": v, "f1.position_error_rms_m": 0.01} for v in vs], {})
                for name, vs in settled.items()]
    fig = spread.seeds_figure(variants, ["f1.settling_time_s"], "s")
    (svg,) = style.save(fig, tmp_path / "seeds", ("svg",))
    texts = " ".join(_text_of(t) for t in _svg_texts(svg))
    ticks = [_text_of(t) for t in _group(svg, "axes:f1.settling_time_s").iter(f"{SVG}text")]
    assert ticks[:4] == ["1/3", "settled", "3/3", "settled"], ticks  # beside each variant's values
    assert "lucky" in texts and "steady" in texts  # the legend names them
    ids = {g.get("id") for g in ET.parse(svg).getroot().iter(f"{SVG}g")}
    assert "mean:steady" in ids and "mean:lucky" not in ids  # the lucky run alone would look fastest
    assert "missing:lucky" in ids and "missing:steady" not in ids
    rows = [dict(r, run_id=f"{v.label}{k}", status="ok") for v in variants for k, r in enumerate(v.rows)]
    groups = [VariantRuns("a.toml", "a", v.label, [None] * 3, rows[3 * k:3 * k + 3]) for k, v in enumerate(variants)]
    md = results_markdown(groups, "t")
    line = next(x for x in md.splitlines() if x.startswith("| f1.settling_time_s |"))
    assert "1.2 (1/3 settled)" in line and "(3/3 settled)" in line
    never = [spread.Variant("never", [{"f1.settling_time_s": None, "f1.position_error_rms_m": 0.01}] * 3, {})]
    assert "f1.settling_time_s" in spread.headline_keys(never)  # no run settled: the panel says 0/3


def test_sweep_axis_names_the_parameter_with_its_unit_on_a_log_axis(tmp_path):
    variants = _variants()  # alpha1 = 1, 2, 4: geometric
    fig = spread.sweep_figure(variants, spread.headline_keys(variants), "controllers.l_psi_fl.alpha1", "t")
    assert fig.axes[0].get_xscale() == "log"
    (svg,) = style.save(fig, tmp_path / "sweep", ("svg",))
    texts = [_text_of(t) for t in _svg_texts(svg)]
    assert not any("controllers.l_psi_fl.alpha1" in t for t in texts)
    label = next(t for t in texts if "(l_psi_fl)" in t)  # mathtext: one glyph per span, in any order
    assert "α" in label and "–" in label and "alpha" not in label
    assert _tick_values(_group(svg, "axes:f1.position_error_rms_m"), "x") == [1.0, 2.0, 4.0]
    assert style.param_label("robots[1].l_d") == "l_d (robots[1]) [m]"
    assert not style.geometric([1.0, 2.0, 3.0]) and style.geometric([0.1, 1.0]) and not style.geometric([0.0, 1.0])
