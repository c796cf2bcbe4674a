"""The README's main job (`make demo`)."""
from __future__ import annotations

import sys
from pathlib import Path

from . import paths


def run_demo(a) -> int:
    from .draw import use_headless_backend
    use_headless_backend()
    import matplotlib.pyplot as plt
    import numpy as np
    from tqdm.auto import tqdm

    from .draw import draw_plan, save_figure
    src_path = paths.rplan_source()
    if src_path is None or not Path(src_path).exists():
        print("RPLAN not found: set ERGOSHORT_RPLAN to the Tell2Design colour zip (see README).", file=sys.stderr)
        return 2
    from data_prep.readers import open_source
    from data_prep.vectorize import Rejected, vectorise
    from PIL import Image
    import io
    src = open_source(src_path)
    items = src.items()[: a.n]
    fig, axes = plt.subplots(2, len(items), figsize=(2.2 * len(items), 4.6), squeeze=False)
    for k, it in enumerate(tqdm(items, desc="vectorising RPLAN plans")):
        pid, cat = src.load(it)
        axes[0, k].imshow(np.asarray(Image.open(io.BytesIO(src.raw_bytes(it))).convert("RGB")))
        axes[0, k].set_title(f"RPLAN {pid}", fontsize=8)
        axes[0, k].axis("off")
        try:
            draw_plan(vectorise(cat, pid), axes[1, k], title="vector plan")
        except Rejected as e:
            axes[1, k].axis("off")
            axes[1, k].set_title(f"dropped: {e.reason}", fontsize=7)
    fig.tight_layout()
    out = a.out or paths.FIGURES / "demo.png"
    for p in save_figure(fig, out):
        print(f"wrote {p}")
    return 0
