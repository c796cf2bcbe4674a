"""`python -m ergoshort train`: train a model (objective ce or ergo) on prepared data."""
from __future__ import annotations
from .common import parse_sets



def _train_args(p):
    p.add_argument("--preset", default="cpu", help="smoke | cpu | paper")
    p.add_argument("--objective", default="ce", choices=["ce", "ergo"])
    p.add_argument("--data", default="data/rplan", help="folder with train.jsonl and valid.jsonl")
    p.add_argument("--out", required=True, help="run folder (resumes if it holds a checkpoint)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="override settings, e.g. max_steps=500 model.n_layer=6 (unknown keys are errors)")


def _train(a) -> int:
    from ...training.train import check_config, make_config, train
    cfg = make_config(a.preset, parse_sets(a.set), objective=a.objective, data=a.data, out=a.out)
    check_config(cfg)      # before anything is written
    run = train(cfg)
    print(f"run folder: {run}")
    return 0


COMMAND = ('train', 'train a model (objective ce or ergo) on prepared data', _train_args, _train)
