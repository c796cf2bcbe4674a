# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 01 · From RPLAN images to vector plans
#
# The paper trains on RPLAN as vectors: a boundary, a front door and typed room polygons that
# tile the interior. This notebook runs the project's conversion (`data_prep`) on real RPLAN
# images and shows what it does: each source image beside its vector plan, why plans are
# dropped, which room types occur, how long the token sequences are, and the split.
#
# The whole set is converted by `make data` (about 5 minutes on 2 cores); here a sample is
# converted live, and the full-set statistics are read from the prepared folder when it exists.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a few dozen plans, figures go to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
n_convert: int = 600  # plans converted live for the pictures
n_show: int = 16  # plans drawn beside their source image
seed: int = 0  # which converted plans are drawn

# %%
import io
import json
import random

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from data_prep.pipeline import prepare
from data_prep.readers import open_source
from ergoshort.core import paths, tokens as tk
from ergoshort.io.draw import draw_grid, draw_sources_and_plans, save_figure
from ergoshort.core.plan import RoomType, read_jsonl
from ergoshort.apps.samples import NoPlans, tiled_plans

if smoke:
    n_convert, n_show = 48, 8
FIG = paths.figure_dir(smoke, publish)
source = paths.rplan_source()
have_rplan = source is not None and source.exists()
if publish and paths.prepared_data() is None:
    raise NoPlans("figures/ is made from the prepared data, which is missing: run `make data` first")
if have_rplan:
    work = paths.BUILD / "nb01"
    manifest = prepare(source, work, limit=n_convert, workers=1, progress=False)
    plans = [p for s in ("train", "valid", "test") for p in read_jsonl(work / f"{s}.jsonl")]
    print(f"real RPLAN: converted {manifest['total']} plans from {source.name}: kept {manifest['kept']}, "
          f"dropped {manifest['dropped']}")
else:
    plans = tiled_plans(n_convert)
    manifest = {"total": len(plans), "kept": len(plans), "dropped": {}, "imperfect_kept": {}, "duplicates": 0,
                "splits": {"made here": len(plans)}}
    print(f"RPLAN NOT FOUND: there are no RPLAN images to convert. {len(plans)} plans made by the project "
          "(tilings of the demo outlines) stand in below; they illustrate the code, they are not results. "
          "Set ERGOSHORT_RPLAN and run `make data` for the real notebook.")

# %% [markdown]
# ## Source images beside the vector plans
# Interior walls (white in the rendering) are handed to the rooms on either side, so the rooms
# tile the interior exactly; the black ring is the exterior wall, the red stretch the front door.

# %%
shown = random.Random(seed).sample(plans, min(n_show, len(plans)))
if have_rplan:
    src = open_source(source)
    names = {n.split("/")[-1].split(".")[0]: n for n in src.items()[: n_convert]}
    images = [np.asarray(Image.open(io.BytesIO(src.raw_bytes(names[p.id]))).convert("RGB")) for p in shown]
    fig = draw_sources_and_plans(images, shown, [f"RPLAN {p.id}" for p in shown])
else:   # no source images: the project-made plans alone
    fig = draw_grid(shown, ncols=4, titles=[f"made here: {p.id}" for p in shown])
save_figure(fig, FIG / "data_conversion.png")
plt.show()

# %% [markdown]
# ## The whole set: drop reasons, room types, sequence lengths, split
# Read from the prepared folder (`make data`) when it is there, else from the sample above.

# %%
full = paths.prepared_data()
if full is not None and not smoke:
    manifest = json.loads((full / "manifest.json").read_text())
    plans = [p for s in ("train", "valid", "test") for p in read_jsonl(full / f"{s}.jsonl")]
print(json.dumps({k: manifest[k] for k in ("total", "kept", "dropped", "imperfect_kept", "duplicates", "splits")}, indent=1))

fig, axes = plt.subplots(1, 4, figsize=(16, 3.4))
dropped = {f"dropped: {k.replace('_', ' ')}": v for k, v in manifest["dropped"].items()}
imperfect = {f"kept: {k.replace('_', ' ')}": v for k, v in manifest.get("imperfect_kept", {}).items()}
axes[0].barh(list(dropped) + list(imperfect), list(dropped.values()) + list(imperfect.values()),
             color=["#888"] * len(dropped) + ["#B8D8BA"] * len(imperfect), edgecolor="#444")
axes[0].set_title(f"of {manifest['total']:,} plans: dropped, and kept though imperfect", fontsize=9)
axes[0].set_xlabel("plans")
if not dropped and not imperfect:
    axes[0].text(0.5, 0.5, "none", transform=axes[0].transAxes, ha="center", va="center", color="#777777")
axes[0].tick_params(labelsize=7)
counts = np.bincount([int(r.type) for p in plans for r in p.rooms], minlength=13)
axes[1].bar([t.label for t in RoomType], counts, color=[t.color for t in RoomType], edgecolor="#444")
axes[1].set_title("rooms by type", fontsize=9)
axes[1].set_ylabel("rooms")
axes[1].tick_params(axis="x", rotation=70, labelsize=7)
lengths = [len(tk.encode_ids(p)) for p in plans]
axes[2].hist(lengths, bins=40, color="#A6C8E0", edgecolor="#444")
axes[2].axvline(tk.CONTEXT_LENGTH, color="red", linestyle="--", label=f"context {tk.CONTEXT_LENGTH}")
axes[2].set_title(f"sequence length (median {int(np.median(lengths))})", fontsize=9)
axes[2].set_xlabel("tokens")
axes[2].set_ylabel("plans")
axes[2].legend(fontsize=7)
axes[3].bar(list(manifest["splits"]), list(manifest["splits"].values()), color="#B8D8BA", edgecolor="#444")
axes[3].set_title("split (copies of one image share a split)", fontsize=9)
axes[3].set_ylabel("plans")
fig.tight_layout()
save_figure(fig, FIG / "data_statistics.png")
plt.show()
