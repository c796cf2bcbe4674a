"""The plan studio behind notebook 08: pick a boundary and a door, generate with a model and a
decoding (programme optional), read the plan's Table 1 checks and its explanation, lock rooms
and regenerate the rest, export. `Studio` holds the logic (usable without widgets);
`studio_widget` lays ipywidgets over it.
"""
from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

from ..core.plan import FloorPlan, FrontDoor, canonical_polygon
from ..generation.config import Stopped

DOOR_WIDTH = 14          # grid units (about 1 m), or the whole edge when it is shorter


def parse_vertices(text: str) -> tuple:
    """'x,y; x,y; ...' (or one point per line) -> a canonical boundary on the 256 grid.

    >>> parse_vertices("40,40; 200,40; 200,160; 40,160")
    ((40, 40), (200, 40), (200, 160), (40, 160))
    """
    pts = []
    for part in text.replace("\n", ";").split(";"):
        if part.strip():
            xy = [v.strip() for v in part.replace(" ", ",").split(",") if v.strip()]
            if len(xy) != 2 or not all(v.lstrip("-").isdigit() for v in xy):
                raise ValueError(f"vertex {part.strip()!r}: write x,y with whole numbers")
            x, y = int(xy[0]), int(xy[1])
            if not (0 <= x < 256 and 0 <= y < 256):
                raise ValueError(f"vertex {part.strip()!r}: coordinates are 0..255 on the 256 grid (18 m)")
            pts.append((x, y))
    if len(pts) < 4:
        raise ValueError(f"a boundary needs at least 4 vertices, got {len(pts)}")
    return canonical_polygon(pts)


def door_on_edge(boundary, edge: int, width: int = DOOR_WIDTH) -> FrontDoor:
    """A front door of `width` units centred on boundary edge `edge` (vertex edge -> edge + 1);
    an edge the outline does not have is a ValueError naming its edges."""
    if not 0 <= edge < len(boundary):
        raise ValueError(f"door edge {edge}: the outline has edges 0 to {len(boundary) - 1}")
    (x0, y0), (x1, y1) = boundary[edge], boundary[(edge + 1) % len(boundary)]
    length = abs(x1 - x0) + abs(y1 - y0)
    w = min(width, length)
    t0 = (length - w) // 2
    dx, dy = (x1 > x0) - (x1 < x0), (y1 > y0) - (y1 < y0)
    a = (x0 + dx * t0, y0 + dy * t0)
    b = (a[0] + dx * w, a[1] + dy * w)
    return FrontDoor(a, b).canonical()


def checks(plan: FloorPlan | None) -> dict:
    """Table 1's per-plan checks, the two usability checks and the plausible programme
    ('yes', or 'no (no living room; ...)'), for one plan (None: unparsable)."""
    from ..knowledge.ergonomics import ergonomic_cost
    from ..evaluation.metrics import has_required_rooms, narrow_spaces, plan_geometry
    from ..knowledge.plausible import PlausibleProgramme, describe, problems
    if plan is None:
        return {"parsed": False}
    from ..knowledge.livability import access
    g = plan_geometry([plan])[0]
    measured = g.valid and g.no_overlap              # cost and livability of a plan with overlaps mean nothing
    cost = ergonomic_cost(plan).total if measured else math.nan
    out = {"parsed": True, "valid": g.valid, "fully covered": g.fully_covered, "no overlap": g.no_overlap,
           "covered share": g.coverage, "ergonomic cost m": cost,
           "perfect": (cost == 0) if measured else "not measured: overlaps" if g.valid else "not measured",
           "no narrow spaces": not any(narrow_spaces(r.polygon) for r in plan.rooms),
           "required rooms": has_required_rooms(plan),
           "plausible": describe(problems(plan, PlausibleProgramme.load()))}
    if measured:
        a = access(plan)
        door = a.door_room.label.lower() if a.door_room is not None else "no room"
        out["front door opens into"] = door if a.door_in_circulation else f"{door} (a private room: not livable)"
        out["private rooms off circulation"] = f"{a.private_reached_with_ensuite} of {a.private}"
        out["every room reachable"] = a.reachable
    return out


@dataclass
class Studio:
    prompt: FloorPlan
    plan: FloorPlan | None = None
    error: str | None = None
    history: list = field(default_factory=list)
    _models: dict = field(default_factory=dict)
    fit: object = None           # a fitting.Fit when the outline came from a drawing
    locked: int = 0              # the plan's first rooms, kept from the plan before
    before: tuple | None = None  # after a lock: (the plan before, the indices of its rooms kept)

    @classmethod
    def from_file(cls, path, **fit_kw) -> "Studio":
        """A studio on the outline of a DXF, GeoJSON, SVG or IFC file (`design.fit_file`'s
        arguments: layer, door, scale, tolerance_m); exports go back in the file's frame."""
        studio = cls(FloorPlan(((0, 0), (1, 0), (1, 1), (0, 1)), FrontDoor((0, 0), (1, 0))))
        studio.use_file(path, **fit_kw)
        return studio

    def use_file(self, path, propose_with: str | None = None, **fit_kw):
        """Fit the outline of `path` and make it the prompt (the plan is cleared). With
        `propose_with` (a model's name), a drawing with no front door (or several) gets one
        proposed as `design` proposes it, said in the fitting report."""
        import dataclasses

        from .design import Proposals, choose_door, fit_file
        fitted = fit_file(path, propose=propose_with is not None, **fit_kw)
        if isinstance(fitted, Proposals):
            fitted, note = choose_door(self.model(propose_with), fitted)
            fitted = dataclasses.replace(fitted, steps=fitted.steps + (note.removeprefix("note: "),))
        self.use_prompt(fitted.prompt, fitted)
        return fitted

    def use_prompt(self, prompt: FloorPlan, fit=None) -> None:
        """Make `prompt` the outline; the plan of the one before goes with it (it is not this
        outline's, and an export would name it after the new one)."""
        self.prompt, self.fit, self.plan, self.error, self.locked, self.before = prompt, fit, None, None, 0, None

    def use_upload(self, name: str, content: bytes, folder: str | Path | None = None, **fit_kw):
        """The same for a file's bytes (an ipywidgets FileUpload), kept in `folder` (default
        build/uploads/) under its own name made safe."""
        from ..core import paths
        from ..io.export import safe_name
        from ..core.plan import atomic_write
        stem, dot, suffix = Path(name).name.rpartition(".")
        path = Path(folder or paths.BUILD / "uploads") / f"{safe_name(stem, 'outline')}{dot}{suffix}"
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, [bytes(content)])
        return self.use_file(path, **fit_kw)

    @classmethod
    def from_outline(cls, boundary, door_edge: int = 0, name: str = "studio") -> "Studio":
        b = canonical_polygon(boundary)
        return cls(FloorPlan(b, door_on_edge(b, door_edge), (), name))

    def model(self, name: str):
        from ..training.model import load_model
        if name not in self._models:
            self._models[name] = load_model(name)
        return self._models[name]

    def generate(self, model: str = "ergo", decoding: str = "constrained", samples: int = 1,
                 programme: str | None = None, seed: int = 0, keep: list[int] | None = None,
                 keep_going=None) -> FloorPlan | None:
        """A new plan for the prompt; with `keep`, the current plan's rooms of those indices are
        locked and the rest is written around them. `keep_going(draws)` is asked between draws
        (`GenerateConfig.keep_going`): False stops the run, and the plan before stays."""
        from ..generation.generate import generate
        prompt, keep_rooms = self.prompt, False
        if keep:
            if self.plan is None:
                raise ValueError("nothing to lock: generate a plan first")
            prompt = self.prompt.replace(rooms=tuple(self.plan.rooms[i].canonical() for i in sorted(set(keep))))
            keep_rooms = True
        rec = generate(self.model(model), [prompt], decoding=decoding, samples=samples, seed=seed,
                       progress=False, keep_rooms=keep_rooms, programme=programme or None,
                       keep_going=keep_going)[0]
        previous = self.plan
        self.error, self.plan = rec.error, rec.plan
        self.locked = len(set(keep)) if keep and self.plan is not None else 0
        self.before = (previous, sorted(set(keep))) if self.locked else None
        self.history.append((model, decoding, samples, programme, seed, keep, self.plan))
        return self.plan

    def checks(self) -> dict:
        return checks(self.plan)

    def figure(self):
        """The plan with its explanation, and its checks as a side table."""
        import matplotlib.pyplot as plt

        from ..io.draw import add_legend, draw_plan, overlay_access
        from .explain import draw_explanation, explain
        panels = ["fit"] * (self.fit is not None) + ["before"] * (self.before is not None) + ["plan", "side"]
        widths = {"fit": 1, "before": 1, "plan": 1.5, "side": 1}
        fig, axes = plt.subplots(1, len(panels), figsize=(11.5 + 3.25 * (len(panels) - 2), 5.6),
                                 gridspec_kw={"width_ratios": [widths[p] for p in panels]})
        axes = dict(zip(panels, axes))
        ax, side = axes["plan"], axes["side"]
        if self.fit is not None:
            from .design import draw_fit
            draw_fit(self.fit, axes["fit"])
        if self.before is not None:
            self.draw_before(axes["before"])
        side.axis("off")
        report = ([textwrap.fill(line, 60, subsequent_indent="  ") for line in self.fit.report().splitlines()] + [""]
                  if self.fit is not None else [])
        if self.plan is None:
            draw_plan(self.prompt, ax, title="prompt: boundary and front door" if not self.error
                      else f"unparsable: {self.error.split(':')[0]}")
            number_edges(ax, self.prompt.boundary)
            side.text(0, 1, "\n".join(report), va="top", fontsize=8, family="monospace")
        else:
            e = explain(self.plan)
            found = self.checks()
            draw_explanation(self.plan, ax, title=("after: " if self.before else "") + self.prompt.id, explanation=e)
            if found.get("no overlap"):
                overlay_access(self.plan, ax)
            number_edges(ax, self.plan.boundary)
            mark_locked(ax, self.plan.rooms[:self.locked])
            # a long check (`plausible: no (...)`) wraps under itself rather than off the panel
            rows = [textwrap.fill(f"{k:>17}: {_fmt(v)}", 60, subsequent_indent=" " * 19)
                    for k, v in found.items() if k != "parsed"]
            rows = report + rows + ["", "explanation"] + e.lines()[1:]
            side.text(0, 1, "\n".join(rows), va="top", fontsize=8, family="monospace")
        add_legend(fig, [self.plan or self.prompt], bottom=0.08)
        for a in fig.axes[:-1]:
            a.title.set_fontsize(10)
        return fig

    def draw_before(self, ax) -> None:
        """The plan a lock started from, its kept rooms hatched and numbered as they were: the
        new plan lists them first, as 0, 1, ..."""
        from ..io.draw import draw_plan
        plan, kept = self.before
        draw_plan(plan, ax, labels=True, title="before: rooms " + ", ".join(map(str, kept)) + " locked")
        mark_locked(ax, [plan.rooms[i] for i in kept])
        for new, old in enumerate(kept):
            c = plan.room_polygons()[old].representative_point()
            ax.text(c.x, c.y, f"\n\n{old} -> {new}", fontsize=6, ha="center", va="top", color="#222222")

    def export(self, out: str | Path, formats=("svg", "geojson", "dxf", "ifc")) -> list[Path]:
        """The plan in each format under out/<format>/; an outline from a drawing is written in
        the drawing's frame, so the plan overlays it."""
        from ..io.export import export_plans
        if self.plan is None:
            raise ValueError("nothing to export: generate a plan first")
        frame = self.fit.frame if self.fit is not None else None
        return [p for fmt in formats for p in export_plans([self.plan], Path(out) / fmt, fmt, force=True, frame=frame)]


def number_edges(ax, boundary) -> None:
    """Each boundary edge's number at its midpoint, as "door on edge" counts them."""
    for i, ((x0, y0), (x1, y1)) in enumerate(zip(boundary, boundary[1:] + boundary[:1])):
        ax.text((x0 + x1) / 2, (y0 + y1) / 2, str(i), fontsize=7, ha="center", va="center", color="#444444",
                bbox={"boxstyle": "circle,pad=0.15", "fc": "white", "ec": "#888888", "lw": 0.5})


def mark_locked(ax, rooms) -> None:
    """Locked rooms hatched, with a 'locked' key."""
    from matplotlib.patches import Polygon as MplPolygon
    for r in rooms:
        ax.add_patch(MplPolygon(r.polygon, closed=True, fill=False, hatch="///", edgecolor="#555555", linewidth=0))
    if rooms:
        ax.text(0.0, -0.02, "hatched: locked rooms", transform=ax.transAxes, fontsize=8, va="top", color="#555555")


def rooms_html(plan: FloorPlan, kept=None) -> str:
    """The plan's rooms as text (index, type, vertices). Locked rooms come first in the new plan,
    so each says which room it was."""
    from html import escape
    was = sorted(set(kept or ()))
    lines = [f"{i}: {r.type.label}{f' (locked, was {was[i]})' if i < len(was) else ''} {list(map(list, r.polygon))}"
             for i, r in enumerate(plan.rooms)]
    return '<pre class="studio-rooms" style="font-size: 10px">' + escape("\n".join(lines)) + "</pre>"


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.3f}"
    return str(v)


def studio_widget(studio: Studio, outlines: dict, export_dir: str | Path, model: str = "ergo",
                  decoding: str = "constrained", samples: int = 1, programme: str = "", seed: int = 0):
    """ipywidgets over a Studio: boundary (outline, RPLAN test plan, typed vertices or an
    uploaded drawing), door edge, model, decoding, best of N, programme, seed; Generate; lock
    rooms and regenerate the rest; export (an upload's plans in its own frame). The figure is
    one display that every action updates."""
    StudioPanel(studio, outlines, export_dir, model, decoding, samples, programme, seed).show()


TYPED = "typed vertices"


def _controls(studio: Studio, outlines: dict, model, decoding, samples, programme, seed) -> dict:
    """The prompt and decoding controls, by name. Each wide field has its own layout: one shared
    with the vertices box, which is hidden for a chosen outline, hid the programme field too."""
    import ipywidgets as w
    style, wide = {"description_width": "120px"}, lambda: w.Layout(width="420px")
    names = list(outlines)
    return {
        "outline": w.Dropdown(options=names + [TYPED], description="boundary", style=style,
                              value=next((k for k, p in outlines.items() if p.id == studio.prompt.id), names[0])),
        "vertices": w.Text(value="40,40; 200,40; 200,160; 40,160", description="vertices x,y;", style=style,
                           layout=wide()),
        "door": w.BoundedIntText(value=0, min=0, max=64, description="door on edge", style=style,
                                 tooltip="the boundary edge (numbered in the figure) whose middle gets the front door; "
                                         "0 keeps a chosen outline's own door"),
        "model": w.ToggleButtons(options=["ergo", "ce"], value=model, description="model", style=style),
        "decoding": w.Dropdown(options=["constrained", "constrained-sample", "greedy", "sample"], value=decoding,
                               description="decoding", style=style),
        "samples": w.BoundedIntText(value=samples, min=1, max=32, description="best of N", style=style),
        "programme": w.Text(value=programme, placeholder="bathroom=2,second>=1,balcony<=1", description="programme",
                            style=style, layout=wide()),
        "seed": w.BoundedIntText(value=seed, min=0, max=10 ** 6, description="seed", style=style),
    }


def outline_choice(text: str) -> dict:
    """The studio's "outline" field as `design.fit_file`'s keywords: a number is --pick, other
    text --layer, blank neither.

    >>> outline_choice("3"), outline_choice("Erdgeschoss"), outline_choice("")
    ({'pick': 3}, {'layer': 'Erdgeschoss'}, {})
    """
    if not text:
        return {}
    return {"pick": int(text)} if text.isdigit() else {"layer": text}


def _upload_controls() -> tuple:
    """The file upload and the three fields its fitting reads."""
    import ipywidgets as w
    style, wide = {"description_width": "120px"}, lambda: w.Layout(width="420px")
    upload = w.FileUpload(accept=".dxf,.geojson,.json,.svg,.ifc", multiple=False, description="your outline",
                          layout=w.Layout(width="200px"))
    fields = {"which outline": w.Text(value="", placeholder="a layer, storey or zone name, or the number the "
                                      "refusal lists; blank: the file's", description="which outline",
                                      style=style, layout=wide()),
              "door spec": w.Text(value="", placeholder="EDGE:OFFSET[:WIDTH] m, blank: the file's door",
                                  description="door (drawing)", style=style, layout=wide()),
              "svg scale": w.Text(value="", placeholder="metres per SVG user unit", description="SVG scale",
                                  style=style, layout=wide())}
    return upload, fields


class StudioPanel:
    """The studio's widgets and what each action does to the Studio and the one figure."""

    def __init__(self, studio: Studio, outlines: dict, export_dir, model, decoding, samples, programme, seed):
        import ipywidgets as w
        self.studio, self.outlines, self.export_dir = studio, outlines, export_dir
        self.ui = _controls(studio, outlines, model, decoding, samples, programme, seed)
        self.upload, self.fit_ui = _upload_controls()
        self.uploaded: dict = {}            # dropdown label -> (file name, bytes)
        self.lock = w.SelectMultiple(options=[], description="lock rooms", style={"description_width": "120px"},
                                     rows=6)
        self.status = w.HTML()
        self.buttons = [w.Button(description=d, button_style=s, layout=w.Layout(width="200px")) for d, s in
                        (("Generate", "primary"), ("Regenerate the rest", "info"), ("Export", ""))]
        self.stop = w.Button(description="Stop", button_style="warning", layout=w.Layout(width="200px"),
                             disabled=True)
        self.stopping = False
        self.handle = None

    def show(self):
        import ipywidgets as w
        from IPython.display import display
        self.upload.observe(self.on_upload, names="value")
        self.ui["outline"].observe(self.show_vertices, names="value")
        self.buttons[0].on_click(lambda _: self.start())
        self.buttons[1].on_click(lambda _: self.start(list(self.lock.value)))
        self.buttons[2].on_click(self.export)
        self.stop.on_click(self.ask_to_stop)
        self.show_vertices()
        self.refresh_lock()
        display(w.VBox([w.HBox([w.VBox(list(self.ui.values())), w.VBox([self.lock, *self.buttons, self.stop])]),
                        w.HBox([self.upload, w.VBox(list(self.fit_ui.values()))]), self.status]))
        self.handle = display(self.render(), display_id=True)

    def render(self):
        import matplotlib.pyplot as plt
        fig = self.studio.figure()
        plt.close(fig)
        return fig

    def set_prompt(self):
        src = self.ui["outline"].value
        if src in self.uploaded:
            self.fit_upload(src)
            return
        b = parse_vertices(self.ui["vertices"].value) if src == TYPED else self.outlines[src].boundary
        edge = self.ui["door"].value
        door = self.outlines[src].door if src != TYPED and edge == 0 else door_on_edge(b, edge)
        prompt = FloorPlan(b, door, (), src.replace(" ", "-"))
        if prompt != self.studio.prompt or self.studio.fit is not None:
            self.studio.use_prompt(prompt)

    def refresh_lock(self):
        rooms = self.studio.plan.rooms if self.studio.plan is not None else ()
        self.lock.options = [(f"{i}: {r.type.label}", i) for i, r in enumerate(rooms)]

    def busy(self, on: bool, what: str = ""):
        """While the model writes (seconds to tens of seconds), the buttons wait and say so, and
        Stop is the one that works."""
        for b in (*self.buttons, self.upload):
            b.disabled = on
        self.stop.disabled = not on
        self.stopping = False
        if on:
            self.status.value = f"<i>{what}...</i>"

    def start(self, keep=None):
        """`run` in a thread of its own, so that the kernel hears Stop while the model writes."""
        import threading
        threading.Thread(target=self.run, args=(keep,), daemon=True).start()

    def ask_to_stop(self, _=None):
        self.stopping = True
        self.status.value = "<i>stopping after the draw being written...</i>"

    def progress(self, what: str, draws: int):
        """`keep_going` for the decoder: the draws so far and the seconds, on the status line."""
        import time
        start = time.perf_counter()

        def keep_going(done: int) -> bool:
            if not self.stopping:
                self.status.value = (f"<i>{what}: draw {done} of {draws}, {time.perf_counter() - start:.0f} s "
                                     "(Stop gives up and keeps the plan before)</i>")
            return not self.stopping
        return keep_going

    def show_vertices(self, change=None):
        """The vertices box for typed vertices only; a new outline starts from its own door (an
        edge number belongs to the outline it was typed for)."""
        self.ui["vertices"].layout.display = None if self.ui["outline"].value == TYPED else "none"
        if change is not None:
            self.ui["door"].value = 0

    def run(self, keep=None):
        ui, studio = self.ui, self.studio
        what = "writing the rest around the locked rooms" if keep else "generating"
        self.busy(True, what)
        try:
            if keep is None:
                self.set_prompt()
            studio.generate(ui["model"].value, ui["decoding"].value, ui["samples"].value,
                            ui["programme"].value.strip() or None, ui["seed"].value, keep,
                            keep_going=self.progress(what, max(ui["samples"].value, 1)))
            self.status.value = (f"<b>unparsable</b>: {studio.error}" if studio.plan is None
                                 else rooms_html(studio.plan, keep)
                                 + (f"<br><b>{studio.error}</b>" if studio.error else ""))
        except Stopped as e:
            self.status.value = f"<b>stopped</b> ({e}): the plan before stays"
        except Exception as e:    # a callback's error belongs in the status line, not in the log
            self.status.value = f"<b>error</b>: {_one_line(e)}"
            if keep is None:      # the figure shows no plan that is not the prompt's
                studio.plan, studio.locked = None, 0
        finally:
            self.busy(False)
        self.refresh_lock()
        self.handle.update(self.render())

    def export(self, _):
        try:
            files = self.studio.export(self.export_dir)
            frame = " in the drawing's frame" if self.studio.fit is not None else ""
            self.status.value = (f"exported {len(files)} files to {self.export_dir}{frame}; download: "
                                 + " ".join(download_link(f) for f in files))
        except Exception as e:   # a missing export library, no plan yet
            self.status.value = f"<b>export failed</b>: {_one_line(e)}"

    def fit_upload(self, src):
        scale = self.fit_ui["svg scale"].value.strip()
        name, content = self.uploaded[src]
        chosen = self.fit_ui["which outline"].value.strip()
        self.studio.use_upload(name, content, door=self.fit_ui["door spec"].value.strip() or None,
                               scale=float(scale) if scale else None, propose_with=self.ui["model"].value,
                               **outline_choice(chosen))

    def on_upload(self, change):
        if not change["new"]:
            return
        f = change["new"][0]
        key = f"uploaded: {f['name']}"
        earlier = self.uploaded.get(key)
        self.uploaded[key] = (f["name"], bytes(f["content"]))
        try:
            self.fit_upload(key)
        except Exception as e:      # a refused drawing changes nothing but the status line
            if earlier is None:
                del self.uploaded[key]
            else:
                self.uploaded[key] = earlier
            self.status.value = f"<b>outline refused</b>: {_one_line(e)}"
            return
        outline = self.ui["outline"]
        outline.options = [o for o in outline.options if o not in self.uploaded] + list(self.uploaded)
        outline.value = key
        self.status.value = "<pre style='font-size: 10px'>" + self.studio.fit.report() + "</pre>"
        self.handle.update(self.render())


MAX_LINK_BYTES = 4 << 20      # a plan's files are kB; a link carries the file itself


def download_link(path: Path) -> str:
    """An HTML link that downloads `path` from the page itself (the file inside the link): the
    exports lie outside the folder JupyterLab serves, and a notebook read elsewhere has no server."""
    import base64
    import html
    import mimetypes
    data = Path(path).read_bytes()
    name = html.escape(Path(path).name)
    if len(data) > MAX_LINK_BYTES:
        return f"{name} (too large to link: {len(data) >> 20} MiB, in the folder)"
    kind = mimetypes.guess_type(str(path))[0] or "application/octet-stream"
    return f'<a download="{name}" href="data:{kind};base64,{base64.b64encode(data).decode()}">{name}</a>'


def _one_line(e: BaseException) -> str:
    """An error as the CLI prints it: one line; an unexpected one with its type."""
    import html

    from .guard import known_errors, message
    text = message(e) if isinstance(e, (ValueError, *known_errors())) else f"{type(e).__name__}: {message(e)}"
    return html.escape(text)
