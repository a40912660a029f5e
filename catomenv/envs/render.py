"""Schematic ``rgb_array`` frames of an actuator scene (uint8, (H, W, 3)).

One cell per active module, in the backend's module order (row-major): the fixed module
the active module rolls on (gray), the active module placed at its rolling angle (colour
by state: engaged red, stuck yellow, released white, deactivated pale pink) and the pushed
frame (blue), raised by the cell's share of the elongation. A bar on top shows the
elongation (gray) and the wall force per module (green, + ; purple, -).
"""

from __future__ import annotations

import math

import numpy as np

from ..fidelity.base import STATUS_DEACTIVATED, STATUS_ENGAGED, STATUS_RELEASED, STATUS_STUCK

WIDTH, HEIGHT = 320, 240
BAR = 16
COLOURS = {
    "background": (250, 250, 250),
    "fixed": (150, 150, 150),
    "frame": (70, 110, 200),
    STATUS_ENGAGED: (215, 40, 40),
    STATUS_STUCK: (235, 195, 30),
    STATUS_RELEASED: (255, 255, 255),
    STATUS_DEACTIVATED: (245, 190, 190),
}


def _disc(img: np.ndarray, cx: float, cy: float, rad: float, colour, outline=(40, 40, 40)):
    h, w, _ = img.shape
    x0, x1 = max(int(cx - rad - 1), 0), min(int(cx + rad + 2), w)
    y0, y1 = max(int(cy - rad - 1), 0), min(int(cy + rad + 2), h)
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    d2 = (xx - cx) ** 2 + (yy - cy) ** 2
    img[y0:y1, x0:x1][d2 <= rad * rad] = outline
    img[y0:y1, x0:x1][d2 <= (rad - 1.0) ** 2] = colour


def render_frame(backend, force: float) -> np.ndarray:
    """Frame of ``backend`` (any ActuatorBackend) with wall force ``force`` (N)."""
    img = np.empty((HEIGHT, WIDTH, 3), dtype=np.uint8)
    img[:] = COLOURS["background"]
    n = backend.n_active
    ms = backend.module_state()
    cols = max(1, math.ceil(math.sqrt(n * WIDTH / (HEIGHT - BAR))))
    rows = max(1, math.ceil(n / cols))
    cw, ch = WIDTH / cols, (HEIGHT - BAR) / rows
    rad = max(1.5, min(cw, ch) / 7.0)
    H = backend.elongation
    lift = ((H % backend.cycle) / backend.cycle - 0.5) * rad
    for i in range(n):
        gx, gy = i % cols, i // cols
        bx = gx * cw + cw * 0.3
        by = BAR + gy * ch + ch * 0.55
        st = ms["status"][i]
        ph = float(ms["phase"][i])
        _disc(img, bx, by, rad, COLOURS["fixed"])
        _disc(img, bx, by - 2 * rad, rad, COLOURS["fixed"])
        ax = bx + 2 * rad * math.cos(ph)
        ay = by - 2 * rad * math.sin(ph)
        _disc(img, bx + 4 * rad, by - lift - rad, rad, COLOURS["frame"])
        _disc(img, ax, ay, rad, COLOURS.get(int(st), COLOURS[STATUS_ENGAGED]))
    # top bar: elongation and force per module
    e = min(max(H / backend.stroke, 0.0), 1.0)
    img[: BAR // 2, : int(e * WIDTH)] = (120, 120, 120)
    f = force / (n * backend.force_scale)
    f = min(max(f, -1.0), 1.0)
    mid = WIDTH // 2
    if f >= 0:
        img[BAR // 2 : BAR, mid : mid + int(f * mid)] = (40, 170, 60)
    else:
        img[BAR // 2 : BAR, mid + int(f * mid) : mid] = (140, 60, 170)
    return img


def show(frame: np.ndarray, handle=None):
    """Display ``frame`` in a matplotlib window (``render_mode="human"``); returns the handle."""
    import matplotlib.pyplot as plt

    if handle is None:
        plt.ion()
        fig, ax = plt.subplots()
        ax.axis("off")
        handle = (fig, ax.imshow(frame))
    else:
        handle[1].set_data(frame)
    handle[0].canvas.draw_idle()
    plt.pause(0.001)
    return handle


def close(handle) -> None:
    import matplotlib.pyplot as plt

    plt.close(handle[0])
