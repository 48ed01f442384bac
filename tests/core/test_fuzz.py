"""Fuzzing in CI (issue 12): a fixed budget of random surfaces / strings / options through both
styles and both vector writers (see tests/fuzzing.py; long campaigns: scripts/fuzz.py)."""
import os

from hypothesis import HealthCheck, Phase, given, settings

from fuzzing import cases, check_case, dumps  # noqa: E402

BUDGET = int(os.environ.get("TEXTART_FUZZ_EXAMPLES", "150"))


@settings(max_examples=BUDGET, deadline=None, database=None, derandomize=True,
          phases=[Phase.explicit, Phase.generate],      # no shrinking: a failure prints its case
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(cases())
def test_engine_properties_hold_on_random_input(case):
    outcome, problems = check_case(case)
    assert not problems, f"{outcome}: {problems}\ncase: {dumps(case)[:4000]}"
