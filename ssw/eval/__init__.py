"""The evaluation harness (``ssw eval``): suites, episode runner, parallel engines, report.

- ``ssw.eval.suites``: the paper's suites (mapless, crowd, combined and their -large variants);
- ``ssw.eval.conditions``: perturbations an evaluation runs under (``ssw.envs.perturb`` presets,
  key=value settings, faster or slower crowds);
- ``ssw.eval.runner``: one episode -> ``EpisodeRecord`` -> ``EpisodeResult``;
- ``ssw.eval.parallel``: serial, local worker processes, or Ray; identical results;
- ``ssw.eval.records``: the JSON-lines records of a run;
- ``ssw.eval.report``: summary rows, CSV and the Markdown report;
- ``ssw.eval.pipeline``: ``evaluate(EvalConfig(...), out_dir)`` ties them together.

Names are imported lazily, so ``import ssw.eval.records`` stays light (no gymnasium, no torch).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "EvalConfig": "ssw.eval.pipeline",
    "EvalRun": "ssw.eval.pipeline",
    "evaluate": "ssw.eval.pipeline",
    "SUITES": "ssw.eval.suites",
    "get_suite": "ssw.eval.suites",
    "suite_names": "ssw.eval.suites",
    "EpisodeTask": "ssw.eval.runner",
    "run_episode": "ssw.eval.runner",
    "run_task": "ssw.eval.runner",
    "run_tasks": "ssw.eval.parallel",
    "EpisodeResult": "ssw.eval.records",
    "read_results": "ssw.eval.records",
    "Condition": "ssw.eval.conditions",
    "parse_condition": "ssw.eval.conditions",
    "parse_conditions": "ssw.eval.conditions",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'ssw.eval' has no attribute {name!r}")
