"""The evaluation harness's data: the fixed scenario suites (``eval/suites/*.json``).

``handover make-suites`` writes them from fixed seeds (``handover_gym.suites``); ``load_suite``
reads one by name or any JSON file of scenarios.
"""

from handover_gym.suites import load_suite

__all__ = ["load_suite"]
