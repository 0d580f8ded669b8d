"""A mutation fuzz test of the command line (hypothesis drives bench.fuzz's operators): mutated
built-in scenarios (TOML values, types, deletions, huge and tiny values, strings, many threats,
raw text) and path CSVs, run through the real entry point in this process. Every input must
exit 0, 2 or 3, exit 2 with exactly one line on stderr, never a traceback or a RuntimeWarning,
and --json output must be JSON without NaN. `python -m bench.fuzz --minutes 10` runs the same
operators for long, each input in its own capped process."""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import pytest
from helpers import run_main
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bench.fuzz import Case, Outcome, make_case, violations

pytestmark = pytest.mark.e2e

#: Inputs per run (well under a minute); UAVPLAN_FUZZ_EXAMPLES=2000 for a long hunt.
EXAMPLES = int(os.environ.get("UAVPLAN_FUZZ_EXAMPLES", "45"))


class DataChooser:
    """bench.fuzz's Chooser over hypothesis' data (so failures shrink)."""

    def __init__(self, data: st.DataObject) -> None:
        """Draw from this data object."""
        self.data = data

    def choice(self, options: Any) -> Any:
        """One of the options."""
        return self.data.draw(st.sampled_from(list(options)))

    def integer(self, lo: int, hi: int) -> int:
        """An integer in [lo, hi]."""
        return self.data.draw(st.integers(lo, hi))

    def unit(self) -> float:
        """A float in [0, 1)."""
        return self.data.draw(st.floats(0.0, 1.0, exclude_max=True))


def run_in_process(case: Case) -> tuple[Outcome, list[str]]:
    """Run an input through uavplan.cli.main in a fresh folder; also the RuntimeWarnings it
    raised (recorded, whatever the warning filters)."""
    with tempfile.TemporaryDirectory(prefix="uavplan-fuzz-") as folder:
        for name, text in case.files.items():
            Path(folder, name).write_text(text, encoding="utf-8")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for argv in case.steps:
                run_main(*argv, cwd=folder)
            proc = run_main(*case.argv, cwd=folder)
    runtime = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    return Outcome(proc.returncode, proc.stdout, proc.stderr, 0.0), runtime


@settings(max_examples=EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.data())
def test_mutated_inputs_exit_0_2_or_3_in_one_line(data: st.DataObject) -> None:
    case = make_case(DataChooser(data))
    outcome, runtime = run_in_process(case)
    problems = violations(case, outcome)
    assert not problems, (problems, case.label, case.argv, outcome.stderr[-2000:])
    assert not runtime, (runtime, case.label, case.argv)
