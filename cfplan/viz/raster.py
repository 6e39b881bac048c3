"""The trajectory picture drawn straight into pixels with Pillow: what `plan --depth` and
`plan-scene` write beside every trajectory. matplotlib's import alone costs a third of a
second per process (its figures stay for the evaluation and scene pictures); this takes a
few tens of milliseconds.

Left: the end-effector path, the planner's reference, start, goal and the voxels near the
path (coloured by their distance to it) in an orthographic view from matplotlib's default
angle; right: clearance and distance to the goal over time.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from cfplan.storage.atomic import atomic_write

SIZE = (1170, 500)  # pixels
AZIMUTH, ELEVATION = np.radians(-60.0), np.radians(30.0)
NEAR_PATH = 0.3  # m: voxels farther from the path are left out
BLUE, ORANGE, GREEN, RED = (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40)
GREY, DARK = (190, 190, 190), (40, 40, 40)


@dataclass(frozen=True)
class Frame:
    """A plot area: the data box [x0, x1] x [y0, y1] drawn into the pixel box."""

    left: int
    top: int
    right: int
    bottom: int
    x0: float
    x1: float
    y0: float
    y1: float

    def pixels(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Data coordinates (N,), (N,) -> pixel coordinates (N, 2)."""
        u = self.left + (np.asarray(x) - self.x0) / (self.x1 - self.x0) * (self.right - self.left)
        v = self.bottom - (np.asarray(y) - self.y0) / (self.y1 - self.y0) * (self.bottom - self.top)
        return np.column_stack([u, v])


def nice_ticks(lo: float, hi: float, most: int = 6) -> np.ndarray:
    """Round tick values (1, 2 or 5 times a power of ten apart) inside [lo, hi]; lo alone
    for an empty range."""
    if not hi > lo:
        return np.array([lo + 0.0])
    span = max(hi - lo, 1e-9)
    raw = span / max(most - 1, 1)
    power = 10.0 ** np.floor(np.log10(raw))
    step = next(m * power for m in (1, 2, 5, 10) if m * power >= raw)
    first = np.ceil(lo / step - 1e-9) * step
    ticks = np.arange(first, hi + step * 1e-6, step)
    return np.round(ticks, 10) + 0.0  # + 0.0: no '-0' label


def padded(lo: float, hi: float, pad: float = 0.05) -> tuple[float, float]:
    """The range widened by pad of its span on each side (a flat range by 1)."""
    span = hi - lo if hi > lo else 1.0
    return lo - pad * span, hi + pad * span


def autumn(fraction: np.ndarray) -> np.ndarray:
    """matplotlib's 'autumn' colours (N, 3) uint8: red at 0, yellow at 1."""
    f = np.clip(np.asarray(fraction, float), 0.0, 1.0)
    return np.column_stack([np.full_like(f, 255), 255 * f, np.zeros_like(f)]).astype(np.uint8)


def view_axes() -> tuple[np.ndarray, np.ndarray]:
    """The screen's right and up directions (3,), (3,) in the base frame for the view."""
    a, e = AZIMUTH, ELEVATION
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.array([-np.cos(a) * np.sin(e), -np.sin(a) * np.sin(e), np.cos(e)])
    return right, up


def toward_viewer() -> np.ndarray:
    a, e = AZIMUTH, ELEVATION
    return np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])


def _text(draw: ImageDraw.ImageDraw, xy, text: str, font, anchor: str = "la", fill=DARK):
    draw.text((float(xy[0]), float(xy[1])), text, font=font, anchor=anchor, fill=fill)


def _polyline(draw, pts: np.ndarray, fill, width: int, dashed: bool = False) -> None:
    pts = [tuple(p) for p in np.asarray(pts, float)]
    if len(pts) < 2:
        return
    if not dashed:
        draw.line(pts, fill=fill, width=width, joint="curve")
        return
    for i in range(0, len(pts) - 1, 4):  # two segments drawn, two left out
        draw.line(pts[i : i + 3], fill=fill, width=width)


def _dot(draw, xy, radius: float, fill) -> None:
    x, y = float(xy[0]), float(xy[1])
    draw.ellipse([x - radius, y - radius, x + radius, y + radius], fill=fill)


def _star(draw, xy, radius: float, fill) -> None:
    angles = np.pi / 2 + np.arange(10) * np.pi / 5
    radii = np.where(np.arange(10) % 2 == 0, radius, radius * 0.45)
    pts = [
        (xy[0] + r * np.cos(t), xy[1] - r * np.sin(t)) for r, t in zip(radii, angles, strict=True)
    ]
    draw.polygon(pts, fill=fill, outline=DARK)


def draw_path_view(draw, box: tuple[int, int, int, int], rollout, voxels, goal, fonts) -> None:
    """The 3D panel into the pixel box (left, top, right, bottom)."""
    ee, goal = np.asarray(rollout.ee, float), np.asarray(goal, float)
    lo, hi = np.vstack([ee, goal[None]]).min(0), np.vstack([ee, goal[None]]).max(0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.05
    right, up = view_axes()
    corners = centre + half * np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    screen = np.column_stack([corners @ right, corners @ up])
    (x0, y0), (x1, y1) = screen.min(0), screen.max(0)
    left, top, rgt, bottom = box
    scale = min((rgt - left) / (x1 - x0), (bottom - top) / (y1 - y0))
    mid = np.array([(left + rgt) / 2, (top + bottom) / 2])

    def px(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, float).reshape(-1, 3)
        flat = np.column_stack([p @ right - (x0 + x1) / 2, p @ up - (y0 + y1) / 2])
        return mid + scale * flat * np.array([1.0, -1.0])

    _draw_box(draw, corners, px, centre, half, fonts["small"])
    if len(voxels):
        _draw_voxels(draw, np.asarray(voxels, float)[:, :3], ee, px, box)
    _polyline(draw, px(ee), BLUE, 3)
    _polyline(draw, px(rollout.agent), ORANGE, 1, dashed=True)
    _dot(draw, px(ee[0])[0], 7, GREEN)
    _star(draw, px(goal)[0], 11, RED)


def _draw_box(draw, corners: np.ndarray, px, centre, half, font) -> None:
    """The cube's edges; each axis named, with its range, along its outermost edge (x and
    y: the lowest on screen, z: the leftmost)."""
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(corners[i] != corners[j]) == 1:
                a, b = px(corners[[i, j]])
                draw.line([tuple(a), tuple(b)], fill=GREY, width=1)
    middle = px(centre)[0]
    for axis, name in enumerate("xyz"):
        a, b = _outer_edge(axis, centre, half, px)
        ends = centre - half, centre + half
        outward = (a + b) / 2 - middle
        outward = 18 * outward / max(np.linalg.norm(outward), 1e-9)
        _text(draw, (a + b) / 2 + outward, f"{name} [m]", font, "mm")
        for point, end in zip((0.9 * a + 0.1 * b, 0.1 * a + 0.9 * b), ends, strict=True):
            _text(draw, point + outward, f"{end[axis]:.2f}", font, "mm", (110, 110, 110))


def _outer_edge(axis: int, centre, half, px) -> tuple[np.ndarray, np.ndarray]:
    """Pixel ends (2,), (2,) of the cube edge along `axis` drawn lowest (x, y) or leftmost (z)."""
    best = None
    for sa in (-1, 1):
        for sb in (-1, 1):
            offset = np.full(3, float(sa))
            offset[(axis + 2) % 3] = sb
            offset[axis] = 0.0
            start, end = centre + half * offset, centre + half * offset
            start[axis], end[axis] = centre[axis] - half, centre[axis] + half
            a, b = px(np.vstack([start, end]))
            score = -(a[0] + b[0]) if axis == 2 else a[1] + b[1]
            if best is None or score > best[0]:
                best = (score, a, b)
    return best[1], best[2]


def _draw_voxels(draw, centres: np.ndarray, ee: np.ndarray, px, box) -> None:
    """The voxels within NEAR_PATH of the path, far ones first, red (near) to yellow; those
    that fall outside the panel's box are left out (they would cover the legend)."""
    dist = np.min(np.linalg.norm(centres[:, None] - ee[None, ::5], axis=2), axis=1)
    near = dist < NEAR_PATH
    centres, dist = centres[near], dist[near]
    order = np.argsort(centres @ toward_viewer())
    colours = autumn(dist / NEAR_PATH)
    left, top, right, bottom = box
    for (u, v), c in zip(px(centres[order]), colours[order], strict=True):
        if not (left <= u <= right and top <= v <= bottom):
            continue
        draw.ellipse([u - 3, v - 3, u + 3, v + 3], fill=tuple(int(x) for x in c))


def draw_legend(draw, xy, fonts) -> None:
    x, y = xy
    rows = (("end effector", BLUE, "line"), ("planner reference", ORANGE, "dash"))
    rows += (("start", GREEN, "dot"), ("goal", RED, "star"))
    draw.rectangle([x, y, x + 170, y + 8 + 18 * len(rows)], fill="white", outline=GREY)
    for i, (name, colour, kind) in enumerate(rows):
        cy = y + 13 + 18 * i
        if kind == "line":
            draw.line([(x + 8, cy), (x + 32, cy)], fill=colour, width=3)
        elif kind == "dash":
            draw.line([(x + 8, cy), (x + 16, cy)], fill=colour, width=2)
            draw.line([(x + 24, cy), (x + 32, cy)], fill=colour, width=2)
        elif kind == "dot":
            _dot(draw, (x + 20, cy), 6, colour)
        else:
            _star(draw, (x + 20, cy), 8, colour)
        _text(draw, (x + 40, cy), name, fonts["small"], "lm")


def draw_colour_bar(image, draw, box: tuple[int, int, int, int], fonts) -> None:
    """The voxel colours' scale: distance to the path, 0 (bottom) to NEAR_PATH."""
    left, top, right, bottom = box
    colours = autumn((bottom - np.arange(top, bottom)) / (bottom - top))  # one per row
    strip = np.repeat(colours[:, None, :], right - left + 1, axis=1)
    image.paste(Image.fromarray(strip, "RGB"), (left, top))
    draw.rectangle(box, outline=DARK)
    for value in nice_ticks(0.0, NEAR_PATH, 4):
        y = bottom - value / NEAR_PATH * (bottom - top)
        _text(draw, (right + 4, y), f"{value:.1f}", fonts["small"], "lm")
    _vertical_label(
        image, "voxel distance to path [m]", (right + 44, (top + bottom) // 2), fonts, DARK
    )


def draw_axes(draw, frame: Frame, fonts, xlabel: str, right_side: bool = False) -> None:
    """The frame, ticks and x label of one axis pair; right_side: only the y ticks, on the
    right (a second y axis)."""
    font = fonts["small"]
    if not right_side:
        draw.rectangle([frame.left, frame.top, frame.right, frame.bottom], outline=DARK)
        for x in nice_ticks(frame.x0, frame.x1):
            u = frame.pixels([x], [frame.y0])[0, 0]
            draw.line([(u, frame.bottom), (u, frame.bottom + 5)], fill=DARK)
            _text(draw, (u, frame.bottom + 8), f"{x:g}", font, "ma")
        _text(draw, ((frame.left + frame.right) / 2, frame.bottom + 26), xlabel, font, "ma")
    edge, sign, colour = (frame.right, 1, RED) if right_side else (frame.left, -1, DARK)
    for y in nice_ticks(frame.y0, frame.y1):
        v = frame.pixels([frame.x0], [y])[0, 1]
        draw.line([(edge, v), (edge + 5 * sign, v)], fill=DARK)
        _text(draw, (edge + 8 * sign, v), f"{y:g}", font, "lm" if right_side else "rm", colour)


def draw_time_panel(image, draw, box, rollout, goal, fonts) -> None:
    """Clearance (left axis) and distance to the goal (right axis) over simulated time."""
    t = np.asarray(rollout.t, float)
    clear = np.asarray(rollout.clearance, float)
    dist = np.linalg.norm(np.asarray(rollout.ee, float) - np.asarray(goal, float), axis=1)
    tx = padded(float(t.min()), float(t.max()), 0.02)
    cy = padded(min(float(clear.min()), 0.0), float(clear.max()))
    dy = padded(float(dist.min()), float(dist.max()))
    left, top, right, bottom = box
    fc = Frame(left, top, right, bottom, *tx, *cy)
    fd = Frame(left, top, right, bottom, *tx, *dy)
    zero = fc.pixels([tx[0], tx[1]], [0.0, 0.0])
    draw.line([tuple(zero[0]), tuple(zero[1])], fill=DARK, width=1)
    _polyline(draw, fd.pixels(t, dist), (234, 147, 147), 2)
    _polyline(draw, fc.pixels(t, clear), BLUE, 2)
    draw_axes(draw, fc, fonts, "t [s] (simulated)")
    draw_axes(draw, fd, fonts, "", right_side=True)
    _vertical_label(image, "clearance [m]", (left - 62, (top + bottom) // 2), fonts, DARK)
    _vertical_label(image, "distance to goal [m]", (right + 50, (top + bottom) // 2), fonts, RED)
    _text(draw, (right - 8, top + 8), "end effector to obstacles", fonts["small"], "ra", BLUE)


def _vertical_label(image, text: str, centre, fonts, colour) -> None:
    font = fonts["small"]
    width = int(font.getlength(text)) + 4
    label = Image.new("RGBA", (width, 18), (255, 255, 255, 0))
    ImageDraw.Draw(label).text((width / 2, 9), text, font=font, anchor="mm", fill=colour)
    label = label.rotate(90, expand=True)
    image.paste(label, (int(centre[0] - label.width / 2), int(centre[1] - label.height / 2)), label)


def trajectory_picture(rollout, voxels: np.ndarray, goal: np.ndarray, title: str) -> Image.Image:
    """The picture of one rollout (t (T,), ee (T, 3), agent (T, 3), clearance (T,), cost)
    among voxels (N, 4) with its goal (3,)."""
    image = Image.new("RGB", SIZE, "white")
    draw = ImageDraw.Draw(image)
    fonts = {"small": ImageFont.load_default(12), "title": ImageFont.load_default(15)}
    draw_path_view(draw, (30, 45, 500, 470), rollout, voxels, goal, fonts)
    draw_legend(draw, (12, 40), fonts)
    draw_colour_bar(image, draw, (535, 110, 550, 400), fonts)
    _text(draw, (290, 12), title, fonts["title"], "ma")
    draw_time_panel(image, draw, (690, 45, 1070, 430), rollout, goal, fonts)
    cost = rollout.cost
    _text(draw, (880, 12), f"J = {cost.J:.3f}, contact = {cost.contact}", fonts["title"], "ma")
    return image


def write_trajectory_picture(
    out: str | Path, rollout, voxels: np.ndarray, goal: np.ndarray, title: str
) -> None:
    """trajectory_picture as a PNG at `out`, written beside it and renamed (never half)."""
    image = trajectory_picture(rollout, voxels, goal, title)
    # level 3: half the encoding time of the default 6 for a fifth more bytes
    atomic_write(out, lambda tmp: image.save(tmp, format="PNG", compress_level=3))
