"""The one colour of each robot, shared by its rerun entities, the figures and the video.

The Okabe-Ito palette (Okabe & Ito 2008), which stays distinguishable under the common colour
vision deficiencies. Robot i of a scenario (in file order) gets `ROBOT_ORDER[i % 8]`; compared
variants in time-series figures get `VARIANT_ORDER` so a variant never looks like a robot's path.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

OKABE_ITO: dict[str, str] = {
    "orange": "#E69F00", "sky_blue": "#56B4E9", "bluish_green": "#009E73", "yellow": "#F0E442",
    "blue": "#0072B2", "vermillion": "#D55E00", "reddish_purple": "#CC79A7", "black": "#000000",
}
# Yellow and black last: yellow is faint on a light floor, black reads as a shadow in 3-D.
ROBOT_ORDER = ("orange", "sky_blue", "bluish_green", "reddish_purple", "blue", "vermillion", "yellow", "black")
VARIANT_ORDER = ("blue", "vermillion", "bluish_green", "reddish_purple", "orange", "sky_blue", "black", "yellow")


def _rgb(name: str) -> tuple[float, float, float]:
    h = OKABE_ITO[name].lstrip("#")
    return tuple(int(h[k:k + 2], 16) / 255 for k in (0, 2, 4))  # type: ignore[return-value]


def robot_rgb(i: int) -> tuple[float, float, float]:
    """Colour of robot i as RGB in [0, 1] (matplotlib, MuJoCo rgba)."""
    return _rgb(ROBOT_ORDER[i % len(ROBOT_ORDER)])


def robot_rgba8(i: int, alpha: int = 255) -> tuple[int, int, int, int]:
    """Colour of robot i as 8-bit RGBA (rerun)."""
    r, g, b = robot_rgb(i)
    return round(255 * r), round(255 * g), round(255 * b), alpha


def variant_rgb(k: int) -> tuple[float, float, float]:
    """Colour of compared variant k in time-series figures."""
    return _rgb(VARIANT_ORDER[k % len(VARIANT_ORDER)])


def lab(rgb8: Sequence[float]) -> np.ndarray:
    """CIELAB (D65) of an 8-bit sRGB colour: the space where distance is perceived difference."""
    c = np.asarray(rgb8, float) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ linear
    f = xyz / np.array([0.95047, 1.0, 1.08883])
    f = np.where(f > (6 / 29) ** 3, np.cbrt(f), f / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def delta_e(rgb8_a: Sequence[float], rgb8_b: Sequence[float]) -> float:
    """CIE76 colour difference ΔE between two 8-bit sRGB colours (about 2.3: just noticeable)."""
    return float(np.linalg.norm(lab(rgb8_a) - lab(rgb8_b)))


def robot_rgb8(i: int) -> np.ndarray:
    """Colour of robot i as 8-bit RGB (what a rendered frame holds)."""
    return np.array(robot_rgba8(i)[:3], float)
