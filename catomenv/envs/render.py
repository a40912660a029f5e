"""``rgb_array`` frames of an actuator scene (uint8, (H, W, 3)).

Analytic fidelity (:func:`schematic_frame`): one cell per active module, in the backend's
module order (row-major): the fixed module the active module rolls on (gray), the active
module placed at its rolling angle (colour by state) and the pushed frame (blue), raised by
the cell's share of the elongation.

DEM fidelities (:func:`dem_frame`): the real module positions, a projection of the spheres
on the x-z plane (far ones first): fixed modules gray (the upper frame and the wall blue),
active modules coloured by state, compressive contacts on active modules as dark lines of
width growing with the normal force, weak bonds green.

State colours: engaged red, stuck yellow, released white, idle (attached, not pressing:
jammed) orange, deactivated pale pink. A bar on top shows the elongation (gray) and the
wall force per module (green, + ; purple, -); a red corner square marks ``jammed``.
"""

from __future__ import annotations

import math

import numpy as np

from ..fidelity.base import (
    STATUS_DEACTIVATED,
    STATUS_ENGAGED,
    STATUS_IDLE,
    STATUS_RELEASED,
    STATUS_STUCK,
)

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
    STATUS_IDLE: (245, 140, 20),
    "contact": (30, 30, 30),
    "bond": (40, 160, 60),
    "jammed": (220, 0, 0),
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


def render_frame(backend, force: float, jammed: bool = False) -> np.ndarray:
    """Frame of ``backend`` (any ActuatorBackend) with wall force ``force`` (N): the real
    positions at the DEM fidelities, a schematic for the analytic one."""
    if hasattr(backend, "driver"):
        img = dem_frame(backend)
    else:
        img = schematic_frame(backend)
    _bar(img, backend, force, jammed)
    return img


def _line(img: np.ndarray, x0, y0, x1, y1, width: float, colour) -> None:
    """A line of ``width`` px from (x0, y0) to (x1, y1) (pixel coordinates)."""
    h, w, _ = img.shape
    pad = width / 2.0 + 1.0
    xa, xb = max(int(min(x0, x1) - pad), 0), min(int(max(x0, x1) + pad) + 1, w)
    ya, yb = max(int(min(y0, y1) - pad), 0), min(int(max(y0, y1) + pad) + 1, h)
    if xa >= xb or ya >= yb:
        return
    yy, xx = np.mgrid[ya:yb, xa:xb]
    dx, dy = x1 - x0, y1 - y0
    L2 = dx * dx + dy * dy
    t = np.clip(((xx - x0) * dx + (yy - y0) * dy) / L2, 0.0, 1.0) if L2 > 0 else 0.0
    d2 = (xx - (x0 + t * dx)) ** 2 + (yy - (y0 + t * dy)) ** 2
    img[ya:yb, xa:xb][d2 <= (width / 2.0) ** 2] = colour


def dem_projection(backend):
    """The x-z projection of :func:`dem_frame`: (px, scale px/m, lower corner m, oz), px
    mapping positions (..., 3) in m to pixel coordinates (x, y). Fits every body except
    the pump's device (radius > 10 r) into the frame below the bar."""
    b, r = backend.driver.sim.bodies, backend.r
    big = b.radius > 10.0 * r
    pos, rad = b.pos, b.radius
    lo = np.min(np.where(big[:, None], np.inf, pos - rad[:, None]), axis=0)
    hi = np.max(np.where(big[:, None], -np.inf, pos + rad[:, None]), axis=0)
    s = min((WIDTH - 8) / max(hi[0] - lo[0], r), (HEIGHT - BAR - 8) / max(hi[2] - lo[2], r))
    ox = 4 + 0.5 * ((WIDTH - 8) - s * (hi[0] - lo[0]))
    oz = HEIGHT - 4 - 0.5 * ((HEIGHT - BAR - 8) - s * (hi[2] - lo[2]))

    def px(p):
        p = np.asarray(p, dtype=np.float64)
        return ox + s * (p[..., 0] - lo[0]), oz - s * (p[..., 2] - lo[2])

    return px, s, lo, oz


def dem_frame(backend) -> np.ndarray:
    """The DEM state of ``backend`` (elastic or rigid-frames) projected on x-z."""
    from ..physics import FIXED, WEAK

    img = np.empty((HEIGHT, WIDTH, 3), dtype=np.uint8)
    img[:] = COLOURS["background"]
    sim, sc = backend.driver.sim, backend.scene
    b = sim.bodies
    r = backend.r
    big = b.radius > 10.0 * r  # the pump's device: a wall, drawn as its lower edge
    pos, rad = b.pos, b.radius
    px, s, lo, oz = dem_projection(backend)

    ms = backend.module_state()
    act = np.full(b.n, -1)
    act[sc.active_ids] = np.arange(sc.n_active)
    upper = np.zeros(b.n, dtype=bool)
    upper[sc.upper_ids] = True
    fr = b.frame[sc.upper_ids]
    upper |= np.isin(b.frame, fr[fr >= 0]) & (b.role == FIXED)  # the upper frame
    for i in np.argsort(-pos[:, 1]):  # far (large y) first
        x, z = px(pos[i])
        if big[i]:
            zb = oz - s * (pos[i, 2] - rad[i] - lo[2])
            zb = int(min(max(zb, BAR), HEIGHT - 1))
            img[max(zb - 2, BAR) : zb + 1, :] = COLOURS["frame"]
            continue
        if act[i] >= 0:
            st = ms["status"][act[i]]
            if st == STATUS_ENGAGED and not ms["contact_force"][act[i]] > 0.0:
                st = STATUS_IDLE
            col = COLOURS.get(int(st), COLOURS[STATUS_ENGAGED])
        else:
            col = COLOURS["frame"] if upper[i] else (
                COLOURS["fixed"] if b.role[i] == FIXED else COLOURS[STATUS_RELEASED])
        _disc(img, x, z, max(1.5, s * rad[i]), col)
    c = sim.contacts()
    on_act = (act[c["i"]] >= 0) | (act[c["j"]] >= 0)
    fn = np.maximum(c["fn"], 0.0)
    unit = backend.tau / r
    for k in np.flatnonzero(on_act & ~big[c["i"]] & ~big[c["j"]]):
        (x0, z0), (x1, z1) = px(pos[c["i"][k]]), px(pos[c["j"][k]])
        if c["kind"][k] == WEAK:
            _line(img, x0, z0, x1, z1, 1.5, COLOURS["bond"])
        elif fn[k] > 0.0:
            _line(img, x0, z0, x1, z1, min(1.0 + 1.5 * fn[k] / unit, 0.5 * s * r),
                  COLOURS["contact"])  # fmt: skip
    return img


def schematic_frame(backend) -> np.ndarray:
    """The analytic backend's state as one schematic cell per active module."""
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
        if st == STATUS_ENGAGED and not ms["contact_force"][i] > 0.0:
            st = STATUS_IDLE
        _disc(img, ax, ay, rad, COLOURS.get(int(st), COLOURS[STATUS_ENGAGED]))
    return img


def _bar(img: np.ndarray, backend, force: float, jammed: bool) -> None:
    """Top bar: elongation (gray) and force per module (green +, purple -), jam marker."""
    img[:BAR] = COLOURS["background"]
    n = backend.n_active
    H = backend.elongation
    e = min(max(H / backend.stroke, 0.0), 1.0)
    img[: BAR // 2, : int(e * WIDTH)] = (120, 120, 120)
    f = math.tanh(force / (n * backend.tau / backend.r))  # the wall_force observation
    mid = WIDTH // 2
    if f >= 0:
        img[BAR // 2 : BAR, mid : mid + int(f * mid)] = (40, 170, 60)
    else:
        img[BAR // 2 : BAR, mid + int(f * mid) : mid] = (140, 60, 170)
    if jammed:
        img[:BAR, -BAR:] = COLOURS["jammed"]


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
