import json
import random
from pathlib import Path

import pytest
import torch
from transformers import GPT2LMHeadModel

from ergoshort.core import tokens as tk
from ergoshort.generation.generate import generate, generate_ids
from ergoshort.training.model import MODEL_PRESETS, CheckpointError, build_model, load_model, save_model
from ergoshort.core.plan import Generated
from ergoshort.training.train import lr_at, make_config, read_metrics, train
from synthetic import guillotine_plan, l_shaped_plan


def tiny():
    torch.manual_seed(0)
    return build_model(MODEL_PRESETS["smoke"]).eval()


def test_parity_with_plain_hugging_face_gpt2_when_index_embeddings_are_zero():
    m = tiny()
    with torch.no_grad():
        m.xy_embedding.weight.zero_()
        m.vertex_embedding.weight.zero_()
    ref = GPT2LMHeadModel(m.config).eval()
    ref.load_state_dict({k: v for k, v in m.state_dict().items() if not k.startswith(("xy_", "vertex_"))})
    ids = torch.tensor([tk.encode_ids(l_shaped_plan())])
    assert torch.allclose(m(input_ids=ids).logits, ref(input_ids=ids).logits, atol=1e-6)
    g1 = generate_ids(m, [ids[0, :12].tolist()], max_len=40)[0]
    g2 = ref.generate(ids[:, :12], max_length=40, do_sample=False, eos_token_id=tk.EOS, pad_token_id=tk.PAD)[0].tolist()
    assert g1 == g2[:len(g1)]


def test_index_embeddings_matter_and_the_cache_gives_the_same_logits():
    m = tiny()
    ids = torch.tensor([tk.encode_ids(l_shaped_plan())])
    full = m(input_ids=ids).logits
    xy, vx = tk.indices(ids.numpy())
    shifted = m(input_ids=ids, xy_ids=torch.from_numpy(xy), vertex_ids=torch.from_numpy(vx).roll(1, -1)).logits
    assert not torch.allclose(full, shifted, atol=1e-4)             # vertex index changes the output
    k = 20
    out = m(input_ids=ids[:, :k], use_cache=True)
    cache, step_logits = out.cache, [out.logits[:, -1]]
    for t in range(k, ids.shape[1]):
        o = m(input_ids=ids[:, t:t + 1], xy_ids=torch.from_numpy(xy[:, t:t + 1]),
              vertex_ids=torch.from_numpy(vx[:, t:t + 1]), cache=cache, use_cache=True)
        cache = o.cache
        step_logits.append(o.logits[:, -1])
    assert torch.allclose(torch.stack(step_logits[:-1], 1), full[:, k - 1:-1], atol=1e-5)


def test_the_row_cache_writes_a_retry_over_what_was_rolled_back():
    from ergoshort.decoding.cache import RowCache, left_padded as _left_padded, step as _step
    m = tiny()
    full = tk.encode_ids(l_shaped_plan())
    a, b = full[:14], full[:9]                              # two prompts of different lengths: left padding
    ids, mask, xy, vx, pos, run = _left_padded([a, b], "cpu")
    with torch.no_grad():
        out = m(input_ids=ids, xy_ids=xy, vertex_ids=vx, attention_mask=mask, position_ids=pos, use_cache=True)
        lengths = torch.tensor([len(a), len(b)])
        cache = RowCache(out.cache, ids.shape[1] - lengths, 64)
        seqs = [list(a), list(b)]

        def feed(row_tokens):
            nonlocal lengths, run
            tok = torch.tensor(row_tokens)
            for i, t in enumerate(row_tokens):
                seqs[i].append(t)
            lengths = lengths + 1
            run = torch.where(tk.is_coord(tok), run + 1, 0)
            return _step(m, tok, run, cache.point(lengths), lengths - 1, cache)[1]

        for t in range(5):                                  # row 1 writes 5 tokens of its own plan ...
            feed([full[14 + t], full[9 + t]])
        lengths[1] -= 5                                     # ... and rolls them back
        seqs[1] = seqs[1][:len(b)]
        run[1] = tk.coordinate_runs(torch.tensor([seqs[1]]))[0, -1]
        other = [tk.EOS if t == tk.EOS else tk.coord_token(7 + t % 3) for t in full[9:13]]
        for t in range(4):                                  # the retry writes other tokens over them
            last = feed([full[19 + t], other[t]])
    for i in (0, 1):                                        # both rows: the logits of a fresh run
        ref = m(input_ids=torch.tensor([seqs[i]])).logits[0, -1]
        assert torch.allclose(last[i], ref, atol=1e-5)


def test_the_row_cache_attends_by_length_groups_as_one_call_over_each_rows_columns_would():
    from types import SimpleNamespace
    import torch.nn.functional as F
    from ergoshort.decoding.cache import RowCache
    g = torch.Generator().manual_seed(0)
    B, H, P, D, L = 32, 2, 6, 4, 2

    def prefill(n):
        start = torch.randint(0, 4, (n,), generator=g)
        layers = [SimpleNamespace(keys=torch.randn(n, H, P, D, generator=g), values=torch.randn(n, H, P, D, generator=g))
                  for _ in range(L)]
        return SimpleNamespace(layers=layers), start

    ref = [[torch.zeros(B, H, 80, D), torch.zeros(B, H, 80, D)] for _ in range(L)]    # each row's columns, unpadded

    def remember(rows, pre, start):
        for l, layer in enumerate(pre.layers):
            for i, r in enumerate(rows.tolist()):
                n = P - int(start[i])
                ref[l][0][r, :, :n], ref[l][1][r, :, :n] = layer.keys[i, :, -n:], layer.values[i, :, -n:]

    pre, start = prefill(B)
    cache = RowCache(pre, start, 80)
    remember(torch.arange(B), pre, start)
    lengths = P - start
    for t in range(40):
        grow = torch.rand(B, generator=g) < 0.7                 # rows at their own pace
        lengths = lengths + grow.long()
        if t == 20:                                             # rows that roll back, and rows that start anew
            lengths[:4] -= 3
            new = torch.tensor([5, 9, 17])
            pre, start = prefill(3)
            cache.refill(new, pre, start)
            remember(new, pre, start)
            lengths[new] = P - start
        cache.point(lengths)
        for l in range(L):
            k, v = torch.randn(B, H, 1, D, generator=g), torch.randn(B, H, 1, D, generator=g)
            cache.write(k, v, l)
            ref[l][0][torch.arange(B), :, lengths - 1] = k[:, :, 0]
            ref[l][1][torch.arange(B), :, lengths - 1] = v[:, :, 0]

    def attends_as_each_row_alone(lengths):
        cache.point(lengths)
        B = len(lengths)
        for l in range(L):
            k, v = torch.randn(B, H, 1, D, generator=g), torch.randn(B, H, 1, D, generator=g)
            cache.write(k, v, l)
            ref[l][0][torch.arange(B), :, lengths - 1] = k[:, :, 0]
            ref[l][1][torch.arange(B), :, lengths - 1] = v[:, :, 0]
            q = torch.randn(B, H, 1, D, generator=g)
            W = int(lengths.max())
            own = (torch.arange(W)[None] < lengths[:, None])[:, None, None]
            want = F.scaled_dot_product_attention(q, ref[l][0][:B, :, :W], ref[l][1][:B, :, :W], attn_mask=own)
            assert torch.allclose(cache.attend(q, l, None), want, atol=1e-6)
            keys, _ = cache.update(k, v, l)                     # the library's view: batch order
            for r in range(B):
                assert torch.equal(keys[r, :, :lengths[r]], ref[l][0][r, :, :lengths[r]])

    lengths = lengths + 1
    attends_as_each_row_alone(lengths)
    assert len(cache.groups) > 1 and not cache.in_order       # grouped, sorted storage
    keep = torch.tensor([3, 0, 7, 12, 5, 30, 21, 9, 1, 18])     # a batch too small to group
    cache.keep_rows(keep)
    ref = [[side[keep] for side in layer] for layer in ref]
    attends_as_each_row_alone(lengths[keep] + 1)
    assert len(cache.groups) == 1 and not cache.in_order      # one group over storage as sorted


def test_left_padded_batch_decodes_like_single_prompts():
    m = tiny()
    a = tk.encode_ids(l_shaped_plan(), rooms=False, eos=False)
    b = tk.encode_ids(guillotine_plan(random.Random(1)), rooms=False, eos=False)[:9]
    both = generate_ids(m, [a, b], max_len=60)
    assert both[0] == generate_ids(m, [a], max_len=60)[0]
    assert both[1] == generate_ids(m, [b], max_len=60)[0]


@pytest.mark.parametrize("decoding", ["sample", "constrained-sample"])
def test_a_sampled_plan_depends_on_neither_the_batch_nor_the_prompts_skipped(monkeypatch, decoding):
    monkeypatch.setattr(tk, "try_decode", lambda s, pid: Generated(pid, None, "raw: draw", tuple(s)))   # the raw draws
    rng = random.Random(3)
    prompts = [guillotine_plan(rng, 4, c) for c in "abcde"]
    draw = lambda **kw: {r.id: r.ids for r in generate(tiny(), prompts, decoding=decoding, seed=5,  # noqa: E731
                                                          progress=False, max_len=80, **kw)}
    one = draw(batch_size=5)
    assert draw(batch_size=2) == one == draw(batch_size=1)
    assert draw(batch_size=2, skip={"a", "c"}) == {k: v for k, v in one.items() if k not in "ac"}   # a resumed run
    assert len(set(one.values())) == len(one)          # each prompt draws its own


@pytest.mark.parametrize("decoding", ["sample", "constrained-sample"])
def test_worker_processes_write_the_plans_one_process_writes(decoding):
    rng = random.Random(4)
    prompts = [guillotine_plan(rng, 4, c) for c in "abcde"]
    draw = lambda **kw: [r.to_dict() for r in generate(tiny(), prompts, decoding=decoding, seed=2, batch_size=2,  # noqa: E731
                                                        progress=False, max_len=80, **kw)]
    assert draw(workers=2) == draw()                   # two processes (ergoshort.core.shards) take turns


def test_worker_processes_are_no_more_than_the_cores(monkeypatch):
    """`workers=8` on a machine of 2 cores starts 2 processes (and the same plans)."""
    from ergoshort.core import shards
    real = shards.mp.get_context("fork")

    class Counting:
        started = 0

        def Queue(self):
            return real.Queue()

        def Process(self, *a, **k):
            Counting.started += 1
            return real.Process(*a, **k)
    monkeypatch.setattr(shards.mp, "get_context", lambda method: Counting())
    monkeypatch.setattr(shards, "cores", lambda: 2)
    rng = random.Random(4)
    prompts = [guillotine_plan(rng, 4, c) for c in "abcdef"]
    draw = lambda **kw: [r.to_dict() for r in generate(tiny(), prompts, decoding="sample", seed=2, batch_size=1,  # noqa: E731
                                                        progress=False, max_len=80, **kw)]
    assert draw(workers=8) == draw() and Counting.started == 2


def test_different_seeds_give_different_plans_in_every_batch(monkeypatch):
    monkeypatch.setattr(tk, "try_decode", lambda s, pid: Generated(pid, None, "raw: draw", tuple(s)))   # the raw draws
    prompts = [l_shaped_plan(c) for c in "abc"]
    draw = lambda seed: [r.ids for r in generate(tiny(), prompts, decoding="sample", batch_size=1, seed=seed,  # noqa: E731
                                                    progress=False, max_len=60)]
    a, b = draw(5), draw(6)
    assert draw(5) == a                                  # a seed repeats
    assert all(x != y for x, y in zip(a, b))            # and another seed differs in batch 1 and after


def test_lr_schedules():
    cfg = make_config("smoke", {"schedule": "cyclic", "max_steps": "300", "cycles": "3", "lr": "1e-3", "lr_min": "0"})
    assert lr_at(cfg, 0) == 0 and lr_at(cfg, 50) == pytest.approx(1e-3) and lr_at(cfg, 100) == pytest.approx(0, abs=1e-12)
    lin = make_config("smoke", {"max_steps": "100", "warmup": "10"})
    assert lr_at(lin, 9) == pytest.approx(lin.lr) and lr_at(lin, 100) == pytest.approx(lin.lr_min)


def test_unknown_settings_are_errors():
    from ergoshort.apps.guard import UsageError
    with pytest.raises(UsageError, match="unknown setting 'bogus'"):
        make_config("smoke", {"bogus": "1"})
    with pytest.raises(UsageError, match="model.n_experts"):
        make_config("smoke", {"model.n_experts": "4"})
    with pytest.raises(UsageError, match="setting lr='abc': expected a number"):
        make_config("smoke", {"lr": "abc"})
    assert make_config("smoke", {"model.n_layer": "3"}).model.n_layer == 3


@pytest.mark.parametrize("objective", ["ce", "ergo"])
def test_smoke_training_resume_and_generation(smoke_data, tmp_path, objective):
    run = tmp_path / objective
    cfg = make_config("smoke", {"max_steps": "12"}, objective=objective, data=str(smoke_data), out=str(run))
    train(cfg, progress=False)
    cfg2 = make_config("smoke", {"max_steps": "24"}, objective=objective, data=str(smoke_data), out=str(run))
    train(cfg2, progress=False)                          # resumes from step 12
    steps = [r["step"] for r in read_metrics(run) if "loss" in r]
    assert steps == sorted(steps) and steps[-1] == 24 and len(steps) == len(set(steps))
    assert json.loads((run / "config.json").read_text())["objective"] == objective
    prompt = l_shaped_plan()
    (rec,) = generate(load_model(run), [prompt], progress=False, max_len=80)
    # the trained run continues the prompt: a plan on the prompt's boundary and door, or a
    # sequence that starts with the prompt's tokens and says why it did not parse
    assert rec.id == prompt.id
    if rec.plan is not None:
        assert rec.plan.boundary == prompt.boundary and rec.plan.door == prompt.door and rec.plan.rooms
    else:
        assert rec.code in tk.PARSE_ERRORS
        assert list(rec.ids[:len(tk.encode_ids(prompt, rooms=False, eos=False))]) == tk.encode_ids(prompt, rooms=False, eos=False)


class _Kill(Exception):
    pass


class _KillAt:
    def __init__(self, step):
        self.step = step

    def on_log(self, rec):
        if rec.get("step") == self.step and "loss" in rec:
            raise _Kill()


def test_a_killed_and_resumed_run_ends_with_the_same_weights(smoke_data, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    settings = {"max_steps": "8", "ckpt_every": "100", "log_every": "1", "eval_every": "100"}
    train(make_config("smoke", settings, data=str(smoke_data), out=str(a)), progress=False)
    with pytest.raises(_Kill):
        train(make_config("smoke", settings, data=str(smoke_data), out=str(b)), callbacks=[_KillAt(4)], progress=False)
    train(make_config("smoke", settings, data=str(smoke_data), out=str(b)), progress=False)
    wa, wb = load_model(a).state_dict(), load_model(b).state_dict()
    assert all(torch.allclose(wa[k], wb[k], atol=1e-6) for k in wa)
    losses_b = [r["loss"] for r in read_metrics(b) if "loss" in r]
    assert len(losses_b) == 8                                      # no step lost, none repeated


def test_a_run_stopped_by_its_time_limit_validates_the_weights_it_saves(smoke_data, tmp_path):
    # stops after its first step, far from an evaluation step: the saved model still gets its own
    # validation record, so that budgeted runs of different lengths compare on their last weights
    run = tmp_path / "timed"
    settings = {"max_steps": "50", "eval_every": "40", "max_minutes": "1e-9"}
    train(make_config("smoke", settings, data=str(smoke_data), out=str(run)), progress=False)
    recs = read_metrics(run)
    stop = [r for r in recs if r.get("event") == "stop"][-1]["step"]
    assert 0 < stop < 40
    assert [r["step"] for r in recs if "val_ce" in r] == [stop]


def test_foreign_and_truncated_checkpoints_are_clear_errors(tmp_path):
    with pytest.raises(CheckpointError, match="not a model folder"):
        load_model(tmp_path)
    (tmp_path / "config.json").write_text(json.dumps({"model_type": "bert"}))
    with pytest.raises(CheckpointError, match="not an ergoshort checkpoint"):
        load_model(tmp_path)
    d = save_model(tiny(), tmp_path / "m")
    data = (d / "model.safetensors").read_bytes()
    (d / "model.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="cannot load"):
        load_model(d)


def test_checkpoints_carry_their_own_config_class(tmp_path):
    from transformers import AutoModelForCausalLM

    from ergoshort.training.model import PlanGPTConfig
    d = save_model(tiny(), tmp_path / "m")
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["model_type"] == "plangpt" and cfg["n_xy"] == 3 and cfg["n_vertex"] == tk.CONTEXT_LENGTH // 2 + 2
    assert isinstance(load_model(d).config, PlanGPTConfig)
    auto = AutoModelForCausalLM.from_pretrained(d)                  # plain Hugging Face loading works too
    ids = torch.tensor([tk.encode_ids(l_shaped_plan())])
    assert torch.allclose(auto(input_ids=ids).logits, load_model(d)(input_ids=ids).logits, atol=1e-6)
    # the shipped folders were written as model_type gpt2 with the index sizes: they still load
    for name in ("ce", "ergo"):
        m = load_model(name)
        assert isinstance(m.config, PlanGPTConfig) and m.vertex_embedding.num_embeddings == m.config.n_vertex == 162
    # a plain GPT-2 config (no index vocabularies) is refused, not loaded with random index embeddings
    del cfg["n_vertex"]
    cfg["model_type"] = "gpt2"
    (d / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(CheckpointError, match="not an ergoshort checkpoint"):
        load_model(d)


def test_train_config_defaults_are_the_cpu_preset():
    import dataclasses

    from ergoshort.training.train import TrainConfig
    assert make_config("cpu") == TrainConfig()
    shipped = json.loads((Path(__file__).parents[1] / "ergoshort" / "pretrained" / "ce" / "ergoshort.json").read_text())
    used = shipped["train_config"]
    default = dataclasses.asdict(TrainConfig())
    # the shipped baseline was trained with the defaults, apart from the machine it ran on
    machine = {"threads", "device", "out"}     # where it ran, and its run folder
    assert {k: v for k, v in used.items() if k in default and k not in machine and v != default[k]} == {}


def test_workers_left_out_take_every_core_for_a_long_cpu_run_only(monkeypatch):
    from ergoshort.apps.cli import common
    import os
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2}, raising=False)
    assert common.auto_workers(4007, 8, True) == 3          # best of 8 on the test split: one per core
    assert common.auto_workers(common.AUTO_WORKERS_ROWS, 1, True) == 3
    assert common.auto_workers(common.AUTO_WORKERS_ROWS - 1, 1, True) == 1   # too short to repay the processes' start
    assert common.auto_workers(4007, 8, False) == 1         # worker processes run on the CPU only


def test_plans_written_into_a_file_from_the_library_resume_where_they_stopped(tmp_path):
    from ergoshort.core.plan import read_generated, read_settings
    from ergoshort.generation.config import GenerateConfig
    from ergoshort.generation.tofile import write_plans
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    prompts = [guillotine_plan(random.Random(i)).replace(id=f"p{i}", rooms=()) for i in range(3)]
    out, config = tmp_path / "plans.jsonl", GenerateConfig(decoding="constrained", progress=False)
    first = write_plans(m, prompts[:2], out, config, {"command": "test", "decoding": "constrained"})
    assert (first.plans, first.kept) == (2, 0) and len(first.stats["rolled_back"]) == 2
    assert read_settings(out)["prompts"] == 2 and [r.id for r in read_generated(out)] == ["p0", "p1"]
    again = write_plans(m, prompts, out, config, {"command": "test", "decoding": "constrained"}, resume=True)
    assert (again.plans, again.kept) == (1, 2) and [r.id for r in read_generated(out)] == ["p0", "p1", "p2"]
    assert "1 plans" in again.summary(out) and "2 kept from before" in again.summary(out)
