"""Hugging Face GPT-2 with learned xy-index and vertex-index embeddings (paper section 4.1).

The index embeddings are added to the token embeddings and handed to GPT-2 as `inputs_embeds`
(GPT-2 adds its position embeddings), so training and cached generation share one path.
A checkpoint is a normal Hugging Face folder (config.json + model.safetensors) whose config is a
`PlanGPTConfig` (model_type `plangpt`: GPT-2's settings plus the two index vocabularies); the
training settings that made it ride along in `ergoshort.json` (docs/formats.md). Folders written
before that config class existed (model_type `gpt2` with `n_xy` / `n_vertex`, the shipped ones
among them) still load.
"""
from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn
from transformers import AutoConfig, AutoModelForCausalLM, GPT2Config, GPT2LMHeadModel

from ..core import tokens as tk
from ..core.errors import UserError


@dataclass
class ModelConfig:
    n_layer: int = 4
    n_head: int = 4
    n_embd: int = 128
    n_positions: int = tk.CONTEXT_LENGTH
    dropout: float = 0.0

    def hf_config(self) -> "PlanGPTConfig":
        return PlanGPTConfig(vocab_size=tk.VOCAB_SIZE, n_positions=self.n_positions, n_embd=self.n_embd,
                             n_layer=self.n_layer, n_head=self.n_head, resid_pdrop=self.dropout,
                             embd_pdrop=self.dropout, attn_pdrop=self.dropout, bos_token_id=tk.BOS,
                             eos_token_id=tk.EOS, pad_token_id=tk.PAD, n_xy=3,
                             n_vertex=self.n_positions // 2 + 2, tie_word_embeddings=True)


class PlanGPTConfig(GPT2Config):
    """GPT-2's configuration plus the sizes of the xy-index (`n_xy`: none / x / y) and the
    vertex-index (`n_vertex`: 0 and one per vertex a segment can have) vocabularies."""
    model_type = "plangpt"

    def __init__(self, n_xy: int = 3, n_vertex: int = tk.CONTEXT_LENGTH // 2 + 2, **kw):
        super().__init__(**kw)
        self.n_xy, self.n_vertex = n_xy, n_vertex


MODEL_PRESETS = {
    "smoke": ModelConfig(n_layer=2, n_head=2, n_embd=32),
    "cpu": ModelConfig(n_layer=4, n_head=4, n_embd=128),
    "paper": ModelConfig(n_layer=25, n_head=16, n_embd=256, dropout=0.1),  # the paper's GPT-2, ~20M
}


class PlanGPT(GPT2LMHeadModel):
    """GPT2LMHeadModel whose input embedding is token + xy-index + vertex-index (+ position)."""
    config_class = PlanGPTConfig

    def __init__(self, config: PlanGPTConfig):
        super().__init__(config)
        self.xy_embedding = nn.Embedding(config.n_xy, config.n_embd)
        self.vertex_embedding = nn.Embedding(config.n_vertex, config.n_embd)
        nn.init.normal_(self.xy_embedding.weight, std=0.02)
        nn.init.normal_(self.vertex_embedding.weight, std=0.02)

    def embed(self, ids, xy, vertex):
        vertex = vertex.clamp_max(self.vertex_embedding.num_embeddings - 1)
        return self.transformer.wte(ids) + self.xy_embedding(xy) + self.vertex_embedding(vertex)

    def forward(self, input_ids=None, xy_ids=None, vertex_ids=None, inputs_embeds=None, **kw):
        if inputs_embeds is None:
            if xy_ids is None or vertex_ids is None:
                xy_ids, vertex_ids = tk.indices(input_ids)
            inputs_embeds = self.embed(input_ids, xy_ids, vertex_ids)
        return super().forward(inputs_embeds=inputs_embeds, **kw)

    def prepare_inputs_for_generation(self, input_ids, *args, **kw):
        """transformers' `generate` feeds only the new tokens once it has a cache; their indices
        depend on the tokens before them, so they are worked out on the whole sequence here."""
        inputs = super().prepare_inputs_for_generation(input_ids, *args, **kw)
        ids = inputs.get("input_ids")
        if ids is not None and "xy_ids" not in inputs:
            xy, vx = tk.indices(input_ids)
            inputs["xy_ids"], inputs["vertex_ids"] = xy[:, -ids.shape[1]:], vx[:, -ids.shape[1]:]
        return inputs


AutoConfig.register(PlanGPTConfig.model_type, PlanGPTConfig, exist_ok=True)
AutoModelForCausalLM.register(PlanGPTConfig, PlanGPT, exist_ok=True)


def build_model(cfg: ModelConfig) -> PlanGPT:
    return PlanGPT(cfg.hf_config())


def n_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def save_model(model: PlanGPT, folder: str | Path, extra: dict | None = None, half: bool = False) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if half:
        model = copy.deepcopy(model).to(torch.float16)
    from transformers.utils import logging as hf_logging
    hf_logging.disable_progress_bar()
    model.save_pretrained(folder, safe_serialization=True)
    if extra is not None:
        (folder / "ergoshort.json").write_text(json.dumps(extra, indent=2) + "\n")
    return folder


class CheckpointError(UserError, RuntimeError):
    pass


def resolve(name_or_path: str | Path) -> Path:
    """A shipped model name ('ergo', 'ce'), a run folder (its model/ inside) or a model folder."""
    from ..core import paths
    p = Path(name_or_path)
    if not p.exists() and (paths.PRETRAINED / str(name_or_path)).exists():
        p = paths.PRETRAINED / str(name_or_path)
    if (p / "model" / "config.json").exists():
        p = p / "model"
    if not (p / "config.json").exists():
        shipped = sorted(x.name for x in paths.PRETRAINED.iterdir()) if paths.PRETRAINED.exists() else []
        raise CheckpointError(f"{name_or_path}: not a model folder (no config.json); shipped models: {shipped}")
    return p


def load_model(name_or_path: str | Path, device: str = "cpu", dtype=torch.float32) -> PlanGPT:
    p = resolve(name_or_path)
    try:
        cfg = json.loads((p / "config.json").read_text())
    except json.JSONDecodeError as e:
        raise CheckpointError(f"{p}/config.json is not valid JSON ({e})") from None
    legacy = cfg.get("model_type") == "gpt2" and "n_vertex" in cfg and "n_xy" in cfg
    if cfg.get("model_type") != PlanGPTConfig.model_type and not legacy:
        raise CheckpointError(f"{p}: not an ergoshort checkpoint (model_type={cfg.get('model_type')!r}, "
                              f"expected {PlanGPTConfig.model_type!r})")
    if not (p / "model.safetensors").exists():
        raise CheckpointError(f"{p}: model.safetensors is missing")
    problem = config_problem(cfg)
    if problem:
        raise CheckpointError(f"{p}/config.json: {problem}")
    from transformers.utils import logging as hf_logging
    hf_logging.disable_progress_bar()
    level = hf_logging.get_verbosity()
    hf_logging.set_verbosity_error()   # the library's load report: this function says what matters
    try:
        config = PlanGPTConfig(**{k: v for k, v in cfg.items() if k not in ("model_type", "architectures")}) \
            if legacy else PlanGPTConfig.from_pretrained(p)
        model, info = PlanGPT.from_pretrained(p, config=config, dtype=dtype, output_loading_info=True)
    except Exception as e:  # a truncated file or shapes that disagree surface as several library errors
        if "mismatch" in str(e).lower():
            raise CheckpointError(f"{p}: config.json and model.safetensors disagree on weight shapes") from None
        raise CheckpointError(f"{p}: cannot load the weights ({type(e).__name__}: {_first_line(e)})") from None
    finally:
        hf_logging.set_verbosity(level)
    # strict: weights the config asks for but the file lacks would be random; extra ones, ignored
    tied = {"lm_head.weight"}   # tied to the token embedding, not stored
    missing = sorted(set(info.get("missing_keys", [])) - tied)
    unexpected = sorted(info.get("unexpected_keys", []))
    mismatched = [k for k, *_ in info.get("mismatched_keys", [])]
    for what, keys in (("missing", missing), ("unexpected", unexpected), ("with the wrong shape", mismatched)):
        if keys:
            raise CheckpointError(f"{p}: config.json and model.safetensors disagree: {len(keys)} weights {what} "
                                  f"({', '.join(keys[:3])}{', ...' if len(keys) > 3 else ''})")
    bad = [name for name, w in model.state_dict().items() if w.is_floating_point() and not torch.isfinite(w).all()]
    if bad:
        raise CheckpointError(f"{p}: {len(bad)} weights hold NaN or infinite values ({', '.join(bad[:3])}"
                              f"{', ...' if len(bad) > 3 else ''}); the run that wrote them diverged")
    return model.to(device).eval()


# the most parameters a model folder may ask for: far above any model of this project's (the
# paper-scale preset is a few million), far below what would exhaust a machine's memory
MAX_PARAMETERS = 2_000_000_000


def config_problem(cfg: dict) -> str | None:
    """Why a model folder's config cannot be a plan model of this project, checked before any
    weight is allocated (None: it can): the grammar's vocabularies and context, sizes that are
    whole and positive, heads that divide the width, and a parameter count within bounds.

    >>> config_problem({"vocab_size": 100, "n_positions": 320, "n_embd": 128, "n_layer": 4, "n_head": 4})
    'vocab_size is 100; the plan grammar has 274 tokens'
    >>> config_problem({"vocab_size": 274, "n_positions": 320, "n_embd": 128, "n_layer": 4000, "n_head": 4})
    'n_layer 4000 is more than 256'
    """
    want = {"vocab_size": tk.VOCAB_SIZE}
    for key, value in want.items():
        if cfg.get(key) != value:
            return f"{key} is {cfg.get(key)!r}; the plan grammar has {value} tokens"
    sizes = {"n_positions": (tk.CONTEXT_LENGTH, 1 << 16), "n_embd": (1, 1 << 16), "n_layer": (1, 256),
             "n_head": (1, 1 << 12), "n_xy": (3, 3), "n_vertex": (tk.CONTEXT_LENGTH // 2 + 2, 1 << 16)}
    for key, (lo, hi) in sizes.items():
        v = cfg.get(key, lo if key in ("n_xy", "n_vertex") else None)
        if isinstance(v, bool) or not isinstance(v, int):
            return f"{key} must be a whole number, got {v!r}"
        if not lo <= v <= hi:
            return f"{key} {v} is {'less than ' + str(lo) if v < lo else 'more than ' + str(hi)}"
    if cfg["n_embd"] % cfg["n_head"]:
        return f"n_embd {cfg['n_embd']} is not a multiple of n_head {cfg['n_head']}"
    params = 12 * cfg["n_layer"] * cfg["n_embd"] ** 2 + (tk.VOCAB_SIZE + cfg["n_positions"]) * cfg["n_embd"]
    if params > MAX_PARAMETERS:
        return f"asks for about {params / 1e6:,.0f} million parameters, more than {MAX_PARAMETERS / 1e6:,.0f} million"
    return None


def _first_line(e: Exception, n: int = 200) -> str:
    text = " ".join(str(e).split())
    return text if len(text) <= n else text[: n - 3] + "..."
