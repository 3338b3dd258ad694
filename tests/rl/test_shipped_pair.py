"""The shipped ``ego`` / ``social`` drive: validation crowd scenes (behaviour, not the card's
test figures; those are in assets/policies/*/model_card.json)."""

from __future__ import annotations

import numpy as np

from ssw.eval.pipeline import EvalConfig, evaluate


def test_shipped_pair_reaches_goals_among_pedestrians_that_ignore_it(tmp_path):
    # crowd-val, 2 scenes per group: 4 / 8 / 12 pedestrians x crossing / towards / ahead /
    # random, 24 scenes (each reached 23 in session 32); straight-to-goal (no laser) is the floor
    # (8).
    cfg = EvalConfig(
        suites=("crowd-val",), methods=("ego", "social", "straight"), episodes=2, figures=False
    )
    run = evaluate(cfg, tmp_path / "run", progress=False)
    success = {
        m: np.mean([r.metrics.success for r in run.results if r.method == m]) for m in run.methods
    }
    assert len([r for r in run.results if r.method == "ego"]) == 24
    assert success["ego"] >= 0.85 and success["social"] >= 0.85, success
    assert success["straight"] <= min(success["ego"], success["social"]) - 0.25, success
