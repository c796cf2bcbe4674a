"""Fréchet distance between the features of rendered plans (FID, Heusel et al. 2017), with a
feature network the user supplies: the field's FID uses Inception-v3 pool features, whose weights
are a download this project's machines cannot make (docs/evaluation.md says how to bring them).

The network is a TorchScript file (`torch.jit.save`) that maps a float batch (N, 3, size, size)
in [0, 1] to features (N, D). Plans are drawn as RGB images in the paper's room colours on white,
nearest-neighbour scaled from the 256 grid to `size`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..core.plan import FloorPlan, RoomType
from .realism import type_raster


# The rasters' colours, one per type: kept apart from the figures' palette so that a figure's
# restyling never moves an FID
RASTER_COLORS = ("#A6C8E0", "#F4B6A6", "#B8D8BA", "#F2C1C1", "#C6B7E2", "#D3B8AE", "#F0CDE3", "#CFCFCF", "#D8E2A8",
                 "#BFE4E8", "#E1ECF7", "#FFE0B5", "#CFEBC7")


def _palette() -> np.ndarray:
    """(14, 3) float: white for "no room", then each type's colour."""
    out = np.ones((len(RoomType) + 1, 3))
    for t in RoomType:
        h = RASTER_COLORS[int(t)].lstrip("#")
        out[int(t) + 1] = [int(h[i:i + 2], 16) / 255 for i in (0, 2, 4)]
    return out


def render(plans: Sequence[FloorPlan], size: int) -> np.ndarray:
    """(N, 3, size, size) float32 in [0, 1]."""
    pal = _palette()
    idx = (np.arange(size) * 256 // size)
    imgs = [pal[type_raster(p, 256)[np.ix_(idx, idx)]] for p in plans]
    return np.stack(imgs).transpose(0, 3, 1, 2).astype(np.float32) if imgs else np.zeros((0, 3, size, size), np.float32)


def load_network(path: str | Path):
    import torch
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "no such feature network file", str(path))
    import warnings
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)    # TorchScript is what Inception ports ship as
            net = torch.jit.load(str(path), map_location="cpu")
    except (RuntimeError, ValueError) as e:
        from ..core.errors import UsageError
        raise UsageError(f"{path}: not a TorchScript feature network ({' '.join(str(e).split())[:120]})") from None
    return net.eval()


def features(net, plans: Sequence[FloorPlan], size: int = 299, batch: int = 64) -> np.ndarray:
    import torch
    out = []
    with torch.no_grad():
        for i in range(0, len(plans), batch):
            f = net(torch.from_numpy(render(plans[i:i + batch], size)))
            out.append(f.reshape(f.shape[0], -1).double().numpy())
    return np.concatenate(out) if out else np.zeros((0, 0))


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """||mu_a - mu_b||^2 + Tr(S_a + S_b - 2 (S_a S_b)^(1/2)) of two feature sets."""
    from scipy import linalg
    mu_a, mu_b = a.mean(0), b.mean(0)
    s_a, s_b = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    root = linalg.sqrtm(s_a @ s_b)
    if np.iscomplexobj(root):
        root = root.real          # numerical noise of a nearly singular product
    return float(max(((mu_a - mu_b) ** 2).sum() + np.trace(s_a + s_b - 2 * root), 0.0))


def fid(plans: Sequence[FloorPlan | None], reference: Sequence[FloorPlan], weights: str | Path,
        size: int = 299) -> float:
    """FID of the parsed plans against the reference plans, with the network in `weights`."""
    got = [p for p in plans if p is not None]
    if len(got) < 2 or len(reference) < 2:
        from ..core.errors import UsageError
        raise UsageError("FID needs at least two parsed plans on each side")
    net = load_network(weights)
    return frechet_distance(features(net, got, size), features(net, list(reference), size))
