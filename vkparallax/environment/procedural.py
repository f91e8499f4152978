"""The built-in environments (no file needed): `uniform` (radiance 1 everywhere: the
furnace test of spec §7), `studio` (a grey room lit by two soft boxes) and `sky` (a blue
sky over a grey ground, with a sun), as SRC_W x SRC_H equirect radiance images."""

from __future__ import annotations

import numpy as np

from .prefilter import SRC_H, SRC_W, uv_direction


def _dirs(w: int = SRC_W, h: int = SRC_H) -> np.ndarray:
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    return uv_direction(uu, vv)


def _lobe(d: np.ndarray, toward: tuple[float, float, float], width_deg: float) -> np.ndarray:
    t = np.asarray(toward, np.float64)
    t = t / np.linalg.norm(t)
    c = d @ t
    width = np.radians(width_deg)
    return np.exp((c - 1.0) / (1.0 - np.cos(width)))


def uniform(w: int = SRC_W, h: int = SRC_H) -> np.ndarray:
    return np.ones((h, w, 3))


def studio(w: int = SRC_W, h: int = SRC_H) -> np.ndarray:
    d = _dirs(w, h)
    y = d[..., 1:2]
    room = 0.18 + 0.12 * np.clip(y, -1, 1)  # a lighter ceiling, a darker floor
    img = np.broadcast_to(room, d.shape).copy()
    img += 6.0 * _lobe(d, (0.6, 0.7, 0.5), 12.0)[..., None] * np.array([1.0, 0.97, 0.92])
    img += 2.0 * _lobe(d, (-0.8, 0.35, 0.3), 18.0)[..., None] * np.array([0.9, 0.95, 1.0])
    img += 1.0 * _lobe(d, (0.0, 0.3, -1.0), 25.0)[..., None]
    return img


def sky(w: int = SRC_W, h: int = SRC_H) -> np.ndarray:
    d = _dirs(w, h)
    y = d[..., 1]
    up = np.clip(y, 0, 1)[..., None] ** 0.5
    horizon = np.array([0.85, 0.9, 1.0]) * 1.1
    zenith = np.array([0.2, 0.4, 0.95]) * 0.9
    air = horizon * (1 - up) + zenith * up
    ground = np.array([0.22, 0.2, 0.18])
    img = np.where((y >= 0)[..., None], air, ground)
    img += 40.0 * _lobe(d, (0.4, 0.55, -0.7), 3.5)[..., None] * np.array([1.0, 0.95, 0.85])
    return img


BUILTIN = {"uniform": uniform, "studio": studio, "sky": sky}
