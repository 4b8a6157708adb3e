"""The one colour of each robot, shared by its rerun entities, the figures and the video.

The Okabe-Ito palette (Okabe & Ito 2008), which stays distinguishable under the common colour
vision deficiencies. Robot i of a scenario (in file order) gets `ROBOT_ORDER[i % 8]`; compared
variants in time-series figures get `VARIANT_ORDER` so a variant never looks like a robot's path.
"""

from __future__ import annotations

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
