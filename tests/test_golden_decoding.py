"""The decoders write today what the golden record says they wrote (`golden_decoding.py`): a
restructuring keeps every plan; a change of plans on purpose regenerates the record and says so."""
import json

import pytest

from golden_decoding import CASES, FIXTURE, MODELS, machine, run_case

RECORD = json.loads(FIXTURE.read_text())
CHECKED_ON = RECORD.pop("machines")
WHY_SKIP = (f"the golden record was checked on {CHECKED_ON}, this is {machine()}: other kernels may add in another "
            "order (python tests/golden_decoding.py --vouch on the code before a change adds this machine)")
pytestmark = [pytest.mark.slow, pytest.mark.skipif(machine() not in CHECKED_ON, reason=WHY_SKIP)]


@pytest.fixture(scope="module", params=MODELS)
def model(request):
    from ergoshort.training.model import load_model
    return request.param, load_model(request.param)


@pytest.mark.parametrize("case", [c for c, (kind, _, _) in CASES.items() if kind != "rplan"])
def test_the_decoders_write_the_recorded_plans_for_the_project_prompts(model, case):
    name, m = model
    assert run_case(m, case) == RECORD[f"{name}:{case}"]


@pytest.mark.rplan
@pytest.mark.parametrize("case", [c for c, (kind, _, _) in CASES.items() if kind == "rplan"])
def test_the_decoders_write_the_recorded_plans_for_real_prompts(model, case, real_plans):
    name, m = model
    assert run_case(m, case, real_plans) == RECORD[f"{name}:{case}"]


def test_the_record_covers_every_case_and_model():
    assert set(RECORD) == {f"{m}:{c}" for m in MODELS for c in CASES}
    assert sum(map(len, RECORD.values())) >= 250
