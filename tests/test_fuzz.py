"""A few hundred mutants of the sample mission, the spacecraft loaders and
the scenario text (tests/fuzzing.py; `make fuzz` runs thousands): every
outcome is a ConfigError with paths, a finished run with finite metrics, or
a DivergenceError. HELIOTROPE_FUZZ_SEED picks another campaign."""

import os

from tests import fuzzing

MUTANTS = 400


def test_mutants_never_crash_hang_or_lie():
    seed = int(os.environ.get("HELIOTROPE_FUZZ_SEED", "12"))
    results = fuzzing.campaign(MUTANTS, seed=seed, workers=os.cpu_count() or 2)
    report = fuzzing.summarise(results)
    assert len(results) == MUTANTS, report
    assert not [r for r in results if r["category"] in fuzzing.FAILURES], report
    categories = {r["category"] for r in results}
    # The mutations reach both validation and the run.
    assert {"config_error", "finished"} <= categories, report
