"""An executed notebook made fit to commit and to read on the repository's page without running it:
`make figures` calls this for each notebook it ran at full settings.

    python notebooks/publish.py build/notebooks-full/05_table_results.ipynb notebooks/executed/

Kept: every cell's source and its outputs (printed text, tables, figures). Figures are re-encoded
as 256-colour PNGs (the plots use a few flat colours, so they look the same at a third of the
size). Interactive widgets cannot run on a static page: their saved state goes, and each widget
output keeps a line saying so; the figure every widget cell draws first is a plain image and
stays, as the widget's static picture. Progress bars, run times and papermill's bookkeeping go
too, so a re-run differs where its outputs differ, and so do papermill's injected parameters
cell (the run's parameters stay in the notebook's metadata) and this machine's paths (the
checkout's folder is written as a path relative to it, the home folder as ~).
"""
from __future__ import annotations

import base64
import io
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WIDGET = "application/vnd.jupyter.widget-view+json"
WIDGET_NOTE = "(interactive controls: open this notebook in JupyterLab, `make lab`, to use them)"


def small_png(data: str) -> str:
    """The PNG as a 256-colour palette image, when that is smaller."""
    from PIL import Image
    raw = base64.b64decode(data)
    img = Image.open(io.BytesIO(raw))
    out = io.BytesIO()
    img.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(out, "PNG", optimize=True)
    return base64.b64encode(out.getvalue()).decode("ascii") if out.tell() < len(raw) else data


def without_paths(text):
    """`text` (a string or a notebook's list of lines) with the checkout and the home folder
    written as a reader's paths.

    >>> without_paths(f"read {ROOT}/data/rplan and {Path.home()}/x")
    'read data/rplan and ~/x'
    """
    if isinstance(text, list):
        return [without_paths(t) for t in text]
    if not isinstance(text, str):
        return text
    return text.replace(f"{ROOT}/", "").replace(str(ROOT), ".").replace(str(Path.home()), "~")


def light_output(out: dict) -> dict:
    if "text" in out:
        out = {**out, "text": without_paths(out["text"])}
    data = out.get("data")
    if isinstance(data, dict):
        if WIDGET in data:
            data = {"text/plain": WIDGET_NOTE}
        elif "image/png" not in data:
            data = {k: without_paths(v) if k.startswith("text/") else v for k, v in data.items()}
        else:
            png = data["image/png"]
            data = {**data, "image/png": small_png("".join(png) if isinstance(png, list) else png)}
        out = {**out, "data": data}
    return out


def progress_bar(out: dict) -> bool:
    """A tqdm bar: carriage returns on stderr, a new line of rates on every run."""
    text = out.get("text", "")
    text = "".join(text) if isinstance(text, list) else text
    return out.get("output_type") == "stream" and out.get("name") == "stderr" and "\r" in text


def publish(src: Path, folder: Path) -> Path:
    nb = json.loads(Path(src).read_text(encoding="utf-8"))
    nb["metadata"].pop("widgets", None)
    nb["metadata"].get("papermill", {}).update({k: None for k in ("start_time", "end_time", "duration")})
    nb["cells"] = [c for c in nb["cells"] if "injected-parameters" not in c.get("metadata", {}).get("tags", [])]
    for cell in nb["cells"]:
        cell.get("metadata", {}).pop("papermill", None)
        cell.get("metadata", {}).pop("execution", None)
        if cell["cell_type"] == "code":
            cell["outputs"] = [light_output(o) for o in cell.get("outputs", []) if not progress_bar(o)]
    folder.mkdir(parents=True, exist_ok=True)
    dst = folder / Path(src).name
    tmp = dst.with_name(f".{dst.name}.tmp")
    tmp.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    tmp.replace(dst)
    return dst


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print("usage: python notebooks/publish.py EXECUTED.ipynb FOLDER", file=sys.stderr)
        raise SystemExit(2)
    dst = publish(Path(sys.argv[1]), Path(sys.argv[2]))
    print(f"published {dst} ({dst.stat().st_size // 1024} kB)")
