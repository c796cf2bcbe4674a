"""The project's own apartment outlines, each with a front door: the demo's prompts and the seeds
of the project-made plans (`samples.tiled_plans`). Grid units; 256 = 18 m."""
from __future__ import annotations

from ..core.plan import FloorPlan, FrontDoor, canonical_polygon

DEMO_BOUNDARIES = {
    "rectangle": ([(48, 64), (208, 64), (208, 192), (48, 192)], ((120, 64), (136, 64))),
    "L-shape": ([(40, 40), (200, 40), (200, 128), (128, 128), (128, 216), (40, 216)], ((200, 60), (200, 76))),
    "T-shape": ([(32, 48), (224, 48), (224, 120), (168, 120), (168, 208), (88, 208), (88, 120), (32, 120)],
                ((120, 208), (136, 208))),
    "U-shape": ([(40, 56), (104, 56), (104, 120), (152, 120), (152, 56), (216, 56), (216, 200), (40, 200)],
                ((120, 200), (136, 200))),
    "stepped": ([(40, 80), (120, 80), (120, 40), (216, 40), (216, 168), (168, 168), (168, 216), (40, 216)],
                ((40, 120), (40, 136))),
    "wide": ([(24, 80), (232, 80), (232, 176), (24, 176)], ((232, 112), (232, 128))),
}


def demo_prompts() -> list[FloorPlan]:
    return [FloorPlan(canonical_polygon(b), FrontDoor(*d).canonical(), (), name)
            for name, (b, d) in DEMO_BOUNDARIES.items()]
