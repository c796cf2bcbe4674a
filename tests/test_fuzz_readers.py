"""A seeded mutator over the four drawing readers and the fitting after them: numbers swapped for
NaN, infinities, huge values, strings, lists and nothing; bytes cut and repeated; GeoJSON nodes
swapped for values of other types. Every mutant is either fitted (a prompt) or refused with an
`OutlineError` whose message, as the CLI prints it, is one short line. Never another exception."""
import json
import random
import re

import pytest

from ergoshort.apps.design import fit_file
from ergoshort.io.export import export_plans
from ergoshort.io.fitting import OutlineError
from ergoshort.apps.guard import message
from ergoshort.apps.outlines import demo_prompts

pytest.importorskip("ezdxf", reason="the export extra (ezdxf) is not installed")
pytest.importorskip("ifcopenshell", reason="the export extra (ifcopenshell) is not installed")

NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:e-?\d+)?")
SWAPS = [b"nan", b"inf", b"-inf", b"1e400", b"1e308", b"a", b"", b"-5", b"0", b"10m", b"'x'", b"[]", b"{}",
         b"null", b"true", b'"a"', b"[1]", b"[[1,2]]", b"9" * 30]
NODES = [None, "a", 5, [3, 4], {"x": 1}, [], float("nan"), 1e308, True, [["a", "b"]], -1, [[0, 0], [0, 0]]]
PATH_SVG = (b'<svg xmlns="http://www.w3.org/2000/svg" data-units="m"><path id="boundary" d="M1,1 L12,1 L12,9 '
            b'L1,9 Z"/><line id="door" x1="3" y1="1" x2="4" y2="1" transform="translate(0.5,0)"/></svg>')
MUTANTS = {"svg": 200, "dxf": 150, "geojson": 200, "ifc": 150}


def mutate_bytes(data: bytes, rng: random.Random) -> bytes:
    data = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        k, numbers = rng.random(), list(NUMBER.finditer(bytes(data)))
        i = rng.randrange(len(data))
        if k < 0.6 and numbers:
            m = rng.choice(numbers)
            data[m.start():m.end()] = rng.choice(SWAPS)
        elif k < 0.75:
            del data[i:i + rng.randint(1, 40)]
        elif k < 0.9:
            data[i:i] = data[i:i + rng.randint(1, 200)]
        else:
            data[i] = rng.randrange(256)
    return bytes(data)


def mutate_json(data: bytes, rng: random.Random) -> bytes:
    obj, slots = json.loads(data), []

    def walk(node):
        items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
        for key, value in items:
            slots.append((node, key))
            walk(value)
    walk(obj)
    node, key = rng.choice(slots)
    node[key] = rng.choice(NODES)
    return json.dumps(obj).encode()


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    folder = tmp_path_factory.mktemp("seeds")
    plan = demo_prompts()[1]
    out = {fmt: [export_plans([plan], folder / fmt, fmt)[0].read_bytes()] for fmt in MUTANTS}
    out["svg"].append(PATH_SVG)
    return out


@pytest.mark.parametrize("fmt", list(MUTANTS))
def test_a_mutated_drawing_is_fitted_or_refused_in_one_line(fmt, seeds, tmp_path):
    assert fit_file_ok(seeds[fmt][0], fmt, tmp_path)          # the seeds themselves are fitted
    refused = 0
    for i in range(MUTANTS[fmt]):
        rng = random.Random(i)
        seed = rng.choice(seeds[fmt])
        data = mutate_json(seed, rng) if fmt == "geojson" and i % 2 else mutate_bytes(seed, rng)
        path = tmp_path / f"mutant{i}.{fmt}"
        path.write_bytes(data)
        try:
            fit_file(path)
        except OutlineError as e:
            line = message(e)
            assert "\n" not in line and len(line) <= 400 and line.startswith(str(path)), (i, line)
            refused += 1
    assert refused > MUTANTS[fmt] // 4          # the mutants do break files


def fit_file_ok(data: bytes, fmt: str, tmp_path) -> bool:
    path = tmp_path / f"seed.{fmt}"
    path.write_bytes(data)
    return fit_file(path).prompt is not None


def test_the_studio_upload_takes_mutants_into_its_status_line(seeds, tmp_path, monkeypatch):
    """The same mutants through the studio's upload callback: a refusal is a status line and
    leaves the prompt as it was; no mutant raises out of the callback."""
    pytest.importorskip("ipywidgets")
    from ergoshort.core import paths
    from ergoshort.apps.studio import Studio, StudioPanel
    monkeypatch.setattr(paths, "BUILD", tmp_path)          # the uploads' folder

    class Handle:
        def update(self, fig):
            __import__("matplotlib.pyplot").pyplot.close(fig)
    prompts = {p.id: p for p in demo_prompts()}
    panel = StudioPanel(Studio(demo_prompts()[0]), prompts, tmp_path / "exports", "ce", "constrained", 1, "", 0)
    panel.handle = Handle()
    for fmt in MUTANTS:
        for i in range(12):
            rng = random.Random(1000 + i)
            seed = rng.choice(seeds[fmt])
            data = mutate_json(seed, rng) if fmt == "geojson" and i % 2 else mutate_bytes(seed, rng)
            before = panel.studio.prompt
            panel.on_upload({"new": [{"name": f"m{i}.{fmt}", "content": data}]})
            status = panel.status.value
            if status.startswith("<b>outline refused</b>"):
                assert panel.studio.prompt == before and "\n" not in status, (fmt, i)
            else:
                assert panel.studio.fit is not None and panel.studio.prompt == panel.studio.fit.prompt, (fmt, i)
