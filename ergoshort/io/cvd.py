"""Colour vision deficiency, simulated, to check that the plan palette tells every room type
apart for readers with protanopia, deuteranopia or tritanopia too.

The simulation is Machado, Oliveira and Fernandes (2009), "A Physiologically-based Model for
Simulation of Color Vision Deficiency" (IEEE TVCG 15(6)), at severity 1, applied to linear RGB;
distances are CIE 1976 ΔE in CIELAB (D65).
"""
from __future__ import annotations

import numpy as np

MACHADO = {
    "protanopia": np.array([[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216],
                            [-0.003882, -0.048116, 1.051998]]),
    "deuteranopia": np.array([[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413],
                              [-0.011820, 0.042940, 0.968881]]),
    "tritanopia": np.array([[1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602],
                            [0.004733, 0.691367, 0.303900]]),
}
_XYZ = np.array([[0.4124564, 0.3575761, 0.1804375], [0.2126729, 0.7151522, 0.0721750],
                 [0.0193339, 0.1191920, 0.9503041]])
_WHITE = np.array([0.95047, 1.0, 1.08883])


def hex_rgb(colours) -> np.ndarray:
    """'#RRGGBB' strings as sRGB in [0, 1], shape (n, 3)."""
    return np.array([[int(c.lstrip("#")[k:k + 2], 16) / 255 for k in (0, 2, 4)] for c in colours])


def _linear(rgb: np.ndarray) -> np.ndarray:
    return np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)


def _lab_of_linear(lin: np.ndarray) -> np.ndarray:
    xyz = np.clip(lin, 0, 1) @ _XYZ.T / _WHITE
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], axis=1)


def srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    return _lab_of_linear(_linear(np.asarray(rgb, dtype=float)))


def lab_views(rgb: np.ndarray) -> np.ndarray:
    """The colours in CIELAB as seen with typical vision and each simulated deficiency: (4, n, 3)."""
    lin = _linear(np.asarray(rgb, dtype=float))
    return np.stack([_lab_of_linear(lin)] + [_lab_of_linear(lin @ m.T) for m in MACHADO.values()])


def min_distance(rgb: np.ndarray) -> float:
    """The smallest ΔE between two of the colours, over every view (`lab_views`).

    >>> round(min_distance(hex_rgb(["#FF0000", "#00FF00"])), 1) > 0
    True
    """
    v = lab_views(rgb)
    d = np.linalg.norm(v[:, :, None, :] - v[:, None, :, :], axis=-1)
    n = d.shape[1]
    return float(d[:, ~np.eye(n, dtype=bool)].min())
