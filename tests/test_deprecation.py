"""Every 0.1 name still works in 1.x and says when it goes (one helper, one date)."""

from __future__ import annotations

import pytest

import robocage
from robocage._deprecation import REMOVAL


def test_old_names_warn_with_their_removal_date():
    plan = robocage.plan("paper:b")
    with pytest.warns(DeprecationWarning, match=f"removed after {REMOVAL}") as rec:
        assert plan.k == plan.robot_count  # the 0.1 name reads the 1.0 value
    assert "use robot_count" in str(rec[0].message)
    with pytest.warns(DeprecationWarning, match=f"plan\\(robots=\\) is deprecated.*{REMOVAL}"):
        assert robocage.plan("paper:b", robots=3).robot_count == 3
