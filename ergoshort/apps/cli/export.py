"""`python -m ergoshort export`: ship a run's weights in half precision as a named model."""
from __future__ import annotations

import argparse
import os

from ..guard import UsageError, same_path
from ...core.safefile import LinkError, copy_regular, private_folder


def _model_name(text: str) -> str:
    import re
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}", text) or text in (".", ".."):
        raise argparse.ArgumentTypeError(f"{text!r}: a model name is letters, digits, '_', '-' and '.', "
                                         "not a path (it is written to ergoshort/pretrained/NAME)")
    return text


def _export_args(p):
    p.add_argument("run", help="a run folder (holding model/) or a model folder")
    p.add_argument("name", type=_model_name, help="shipped model name, e.g. ergo or ce (ergoshort/pretrained/NAME)")
    p.add_argument("--force", action="store_true", help="replace an existing shipped model of that name")


def _export(a) -> int:
    """Half-precision weights + config + the run's metrics log, loadable by name."""
    import json
    import shutil

    from ...core import paths
    from ...training.model import load_model, resolve, save_model
    src = resolve(a.run)               # a model folder, or a run's model/ (CheckpointError otherwise)
    run = src.parent if src.name == "model" else src
    dest = paths.PRETRAINED / a.name
    if dest.exists():
        if not (dest / "config.json").exists():
            raise UsageError(f"{dest}: exists and is not a model folder; not replacing it")
        if not a.force:
            raise UsageError(f"{dest}: a shipped model of that name exists; --force replaces it")
        if same_path(dest, src):
            raise UsageError(f"{dest}: is the model being exported")
    model = load_model(src)
    extra = json.loads((src / "ergoshort.json").read_text()) if (src / "ergoshort.json").exists() else {}
    paths.PRETRAINED.mkdir(parents=True, exist_ok=True)
    tmp = private_folder(paths.PRETRAINED, a.name)     # nobody else's: no link can be planted there
    save_model(model, tmp, extra=extra, half=True)
    if os.path.lexists(run / "metrics.jsonl"):
        try:
            copy_regular(run / "metrics.jsonl", tmp / "metrics.jsonl")
        except LinkError as e:
            shutil.rmtree(tmp)
            raise UsageError(str(e)) from None
    (tmp / "generation_config.json").unlink(missing_ok=True)
    if dest.exists():
        shutil.rmtree(dest)
    tmp.rename(dest)
    size = sum(f.stat().st_size for f in dest.iterdir()) / 1e6
    print(f"exported {src} -> {dest} ({size:.1f} MB)")
    return 0


COMMAND = ('export', "ship a run's weights in half precision as a named model", _export_args, _export)
