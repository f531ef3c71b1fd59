"""(No tests here.) The one settings factory of the hypothesis property tests (tests/test_properties_*.py).

``derandomize=True`` and no example database: the same examples on every run,
so CI is deterministic.  ``GRANMC_NO_SHRINK=1`` (used by scripts/mutation_pass.py)
skips the shrink phase: a planted bug is still caught by the same example, only
the report is not minimised.
"""
import os

from hypothesis import HealthCheck, Phase, settings


def prop_settings(max_examples: int):
    kw = {}
    if os.environ.get("GRANMC_NO_SHRINK"):
        kw["phases"] = (Phase.explicit, Phase.reuse, Phase.generate)
    return settings(max_examples=max_examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much], **kw)
