"""The baselines behind ssw.policies.make_policy and the Policy protocol."""

from __future__ import annotations

import pytest

from ssw.assets import asset_path
from ssw.policies import make_policy
from ssw.policies.base import Policy
from ssw.policies.dwa import DWAPolicy
from ssw.policies.greedy import GreedyPolicy
from ssw.policies.straight import StraightPolicy


@pytest.mark.parametrize(
    ("name", "cls"), [("greedy", GreedyPolicy), ("dwa", DWAPolicy), ("straight", StraightPolicy)]
)
def test_classical_baselines_by_name(name, cls):
    pol = make_policy(name)
    assert isinstance(pol, cls) and isinstance(pol, Policy)
    assert pol.name == name and pol.privileged is False


@pytest.mark.skipif(
    not asset_path("policies", "cadrl", "policy.pt").is_file(), reason="no shipped checkpoint"
)
def test_shipped_cadrl_by_name():
    from ssw.policies.cadrl import CADRLPolicy

    pol = make_policy("cadrl")
    assert isinstance(pol, CADRLPolicy) and isinstance(pol, Policy)
    assert pol.privileged is True
