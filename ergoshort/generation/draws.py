"""Several plans per boundary, drawn for the diversity measures (`evaluation.diversity`)."""
from __future__ import annotations

from typing import Sequence

from ..core.plan import FloorPlan
from ..evaluation.diversity import summarise
from .generate import generate


def draw_samples(model, prompts: Sequence[FloorPlan], samples: int = 8, seed: int = 0, temperature: float = 1.0,
                 batch_size: int = 64, progress: bool = True) -> list[list[FloorPlan | None]]:
    """`samples` constrained samples per prompt (plans, None where a draw did not parse)."""
    copies = [p.replace(id=f"{p.id}#{k}") for p in prompts for k in range(samples)]
    recs = generate(model, copies, decoding="constrained-sample", seed=seed, temperature=temperature,
                    batch_size=batch_size, progress=progress)
    plans = [r.plan for r in recs]
    return [plans[i * samples:(i + 1) * samples] for i in range(len(prompts))]


def diversity(model, prompts: Sequence[FloorPlan], samples: int = 8, seed: int = 0, temperature: float = 1.0,
              batch_size: int = 64, progress: bool = True) -> dict:
    groups = draw_samples(model, prompts, samples, seed, temperature, batch_size, progress)
    return {**summarise(groups), "temperature": temperature, "seed": seed}
