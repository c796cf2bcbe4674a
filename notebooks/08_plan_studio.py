# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 08 · Plan studio: drive the model
#
# Beyond the paper: choose a boundary and a front door, a model (`ergo`, trained with the
# ergonomic loss, or the `ce` baseline) and a decoding, optionally a room programme
# (`bathroom=2,second>=1,balcony<=1`), and generate. Each plan comes with Table 1's checks and
# its explanation: which room was assigned to which under each rule and how far apart they are.
# Lock the rooms you like and let the model write the rest around them; export the plan to
# SVG, GeoJSON, DXF and IFC. Bring your own outline as a drawing (DXF, GeoJSON, SVG, IFC): the
# studio fits it to the model's grid and exports back in the drawing's frame. The first cells do all of that once with this notebook's
# parameters; the studio below does it interactively.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: the same steps, pictures go to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
outline: str = "L-shape"  # a demo outline, or RPLAN followed by a test plan id when RPLAN is there
model: str = "ergo"  # ergo or ce
decoding: str = "constrained"  # constrained, constrained-sample, greedy or sample
best_of: int = 1  # best of N constrained samples; 1 for a single draw
programme: str = "none"  # room counts in the form of generate --programme; none for no programme
seed: int = 0  # sampling seed
lock: str = "kitchen,bathroom"  # rooms kept when regenerating the rest, by type or index

# %%
import matplotlib.pyplot as plt

from ergoshort.core import paths
from ergoshort.apps.demo import demo_prompts
from ergoshort.io.draw import save_figure
from ergoshort.generation.generate import kept_rooms
from ergoshort.apps.samples import notebook_plans
from ergoshort.apps.studio import Studio, studio_widget

FIG = paths.figure_dir(smoke, publish)
outlines = {p.id: p for p in demo_prompts()}
test, source_note = notebook_plans("test", 12 if smoke else 200, smoke, publish)
if source_note.startswith("real"):
    outlines.update({f"RPLAN {p.id}": p.replace(rooms=()) for p in test})
print(source_note)
print(f"{len(outlines)} boundaries to choose from: {', '.join(list(outlines)[:8])} ...")
studio = Studio(outlines.get(outline, next(iter(outlines.values()))))

# %% [markdown]
# ## One plan, its checks and its explanation

# %%
prog = None if programme in ("", "none") else programme
studio.generate(model, decoding, best_of, prog, seed)
fig = studio.figure()
save_figure(fig, FIG / "studio_plan.png")
plt.show()

# %% [markdown]
# ## Lock rooms, regenerate the rest
# The locked rooms stay exactly where they are; the decoder starts with their cells taken.

# %%
keep = [i for i, r in enumerate(studio.plan.rooms) if r in kept_rooms(studio.plan, lock).rooms] if studio.plan else []
print(f"locking rooms {keep}: {[studio.plan.rooms[i].type.label for i in keep]}")
studio.generate(model, "constrained", best_of, prog, seed + 1, keep=keep)
fig = studio.figure()
save_figure(fig, FIG / "studio_completed.png")
plt.show()

# %%
files = studio.export(paths.BUILD / "studio")
print(f"exported {len(files)} files: {', '.join(sorted({f.suffix for f in files}))} under build/studio/")

# %% [markdown]
# ## Your own outline
# An outline drawn in CAD comes in as a DXF, GeoJSON, SVG or IFC file (docs/import.md). Here the
# notebook draws one itself with ezdxf, as a CAD user would: an 11 x 9 m L-shaped flat, rotated
# by 30 degrees and a kilometre from the drawing's origin, in millimetres, with its front door on
# a DOOR layer. The studio turns it onto the axes, centres it on the model's 18 m grid, snaps it
# to the 7 cm grid steps and says how far each step moved it; the left panel draws the snapped
# outline over the drawn one, its edges numbered as `--door EDGE:OFFSET` counts them. The
# exported plan is written back in the drawing's own frame and units, so it overlays the drawing.

# %%
import math

import ezdxf

turn = math.radians(30)
def drawn(x, y):
    """Metres on the flat -> millimetres in the drawing: rotated 30 degrees, 1 km east."""
    return (1e6 + 1000 * (x * math.cos(turn) - y * math.sin(turn)), 2e6 + 1000 * (x * math.sin(turn) + y * math.cos(turn)))

doc = ezdxf.new("R2010")
doc.units = ezdxf.units.MM
doc.modelspace().add_lwpolyline([drawn(*p) for p in [(0, 0), (11, 0), (11, 4), (6, 4), (6, 9), (0, 9)]],
                                close=True, dxfattribs={"layer": "BOUNDARY"})
doc.modelspace().add_line(drawn(3, 0), drawn(4, 0), dxfattribs={"layer": "DOOR"})
drawing = paths.BUILD / "studio" / "my_flat.dxf"
drawing.parent.mkdir(parents=True, exist_ok=True)
doc.saveas(drawing)

mine = Studio.from_file(drawing)
print(mine.fit.report())
mine.generate(model, "constrained-sample" if best_of > 1 else "constrained", best_of, prog, seed)
fig = mine.figure()
save_figure(fig, FIG / "studio_outline.png")
plt.show()
files = mine.export(paths.BUILD / "studio" / "my_flat")
print(f"exported {len(files)} files in the drawing's frame, in {mine.fit.frame.unit}")

# %% [markdown]
# ## The studio
# Needs a live kernel: pick, generate, lock (several with Ctrl/Cmd-click), regenerate, export.
# "your outline" uploads a drawing; its fitting report shows below the controls.

# %% tags=["nbval-ignore-output"]
studio_widget(studio, outlines, paths.BUILD / "studio", model=model, decoding=decoding, samples=best_of,
              programme=prog or "", seed=seed)
