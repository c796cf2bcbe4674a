# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 03 · The differentiable ergonomic loss
#
# The cost of notebook 02 uses exact polygon distances, which give no useful gradient. Paper
# section 4 replaces them by a soft distance between the rooms' vertex sets,
# $D(r,s) = \langle e, \mathrm{softmin}(\beta e)\rangle$, combines the rules with soft minima, and
# feeds the model's prediction in through $\bar v$, the expectation of the predicted coordinate
# in a Gaussian window of width $\sigma$ around its most likely value. The per-plan weight
# $\alpha = \mathrm{clamp}(L_E(\text{ground truth})/\gamma, 0, 1)$ mixes it with cross-entropy.
# Below: what each knob does, then an explorer to move rooms and watch the gradient.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: fewer plans, figures go to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
plan_index: int = 0  # which validation plan the explorer starts from
room: int = 1  # which room of it the explorer moves first
beta: float = 10.0  # softmin temperature; the paper uses 10
sigma: float = 1.0  # v-bar window in grid units; the paper uses 1
gamma: float = 30.0  # alpha scale in grid units; the paper uses 30

# %%
import matplotlib.pyplot as plt
import numpy as np
import torch

from ergoshort.core import paths, tokens as tk
from ergoshort.io.draw import save_figure
from ergoshort.apps.explore import loss_explorer, plot_loss_state
from ergoshort.training.loss import ergonomic_loss, expected_coordinate, soft_distance
from ergoshort.apps.samples import notebook_plans

FIG = paths.figure_dir(smoke, publish)
plans, source_note = notebook_plans("valid", 60 if smoke else 2000, smoke, publish)
print(source_note)
plan = plans[plan_index % len(plans)]

# %% [markdown]
# ## Soft distance against beta; v-bar against sigma; alpha against gamma
# Two unit squares 3 apart: as beta grows, D tends to the smallest vertex distance (sqrt 10 here,
# the vertex-to-vertex minimum, not the 3 between edges). v-bar pulls towards the mode as sigma
# shrinks. alpha saturates for plans whose ground truth already costs gamma or more.

# %%
sq = torch.tensor([[0., 0.], [4., 0.], [4., 4.], [0., 4.]], dtype=torch.float64)
betas = np.logspace(-2, 2, 60)
d = [float(soft_distance(sq, sq + torch.tensor([7., 1.], dtype=torch.float64), b)) for b in betas]
v = torch.arange(256, dtype=torch.float64)
logits = torch.full((tk.VOCAB_SIZE,), -30.0, dtype=torch.float64)
logits[tk.COORD_BASE:] = torch.logaddexp(-0.5 * ((v - 120) / 2) ** 2 + np.log(0.6), -0.5 * ((v - 127) / 2) ** 2 + np.log(0.4))
sigmas = np.linspace(0.25, 8, 60)
vb = [float(expected_coordinate(logits, s)[0]) for s in sigmas]
ids = [tk.encode_ids(p) for p in plans]
n = max(map(len, ids))
le_gt, applies = ergonomic_loss(torch.tensor([s + [0] * (n - len(s)) for s in ids]))
le_gt = le_gt[applies].numpy()
gammas = np.linspace(1, 100, 80)
fig, axes = plt.subplots(1, 3, figsize=(13, 3.2))
axes[0].semilogx(betas, d)
axes[0].axhline(10 ** 0.5, color="gray", linestyle="--", label="min vertex distance")
axes[0].set(xlabel="beta", ylabel="D (grid units)", title="soft distance")
axes[0].legend(fontsize=7)
axes[1].plot(sigmas, vb)
axes[1].set(xlabel="sigma (grid units)", ylabel="v-bar", title="v-bar: modes at 120 (0.6) and 127 (0.4)")
axes[2].plot(gammas, [np.clip(le_gt / g, 0, 1).mean() for g in gammas], label="mean alpha")
axes[2].plot(gammas, [np.mean(le_gt >= g) for g in gammas], label="share with alpha = 1")
axes[2].axvline(30, color="gray", linestyle="--")
axes[2].set(xlabel="gamma (grid units)", title=f"alpha over {len(le_gt)} real plans")
axes[2].legend(fontsize=7)
fig.tight_layout()
save_figure(fig, FIG / "loss_knobs.png")
plt.show()

# %% [markdown]
# ## Explorer
# Choose a room, move it, change beta / sigma / gamma: the arrows are $-\partial L_E/\partial$vertex
# (where each vertex would go to lower the loss; longer means a stronger pull), the bars each
# rule's share of $L_E$ (they add up to it). The explorer starts at this notebook's parameters;
# its first state is also saved to the figures folder.

# %% tags=["nbval-ignore-output"]
room = min(max(room, 0), len(plan.rooms) - 1)
fig = plot_loss_state(plan, room=room, beta=beta, sigma=sigma, gamma=gamma)
save_figure(fig, FIG / "loss_explorer.png")
plt.close(fig)
loss_explorer(plan, room=room, beta=beta, sigma=sigma, gamma=gamma)
