"""Report names of policies: shipped names, policy-only files and training checkpoints."""

from __future__ import annotations

import pytest

from siege_mj.reporting.report import policy_label


@pytest.mark.parametrize(
    ("text", "label"),
    [
        ("traditional", "traditional"),
        ("attn_sac", "attn_sac"),
        ("baselines/checkpoints/sac.policy.pt", "sac"),
        ("elsewhere/td3.zip", "td3"),
        ("runs/sac_seed0/best_model.zip", "sac_seed0/best_model"),
        ("runs/sac_seed0/best.policy.pt", "sac_seed0/best"),
        ("runs/sac_seed0/checkpoints/step_000020000/model.zip", "sac_seed0/step_000020000"),
    ],
)
def test_policy_label(text, label):
    assert policy_label(text) == label
