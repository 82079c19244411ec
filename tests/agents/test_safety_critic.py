"""The learned safety critic: labels, fit, the switch to the recovery action, persistence."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import trajext_gym  # noqa: F401
from agents import make_designator
from agents.safety_critic import RiskLabels, SafetyCritic, collect_risk_labels, fit_risk

BOX = gym.spaces.Box(-2.0, 2.0, (3,), np.float32)


@pytest.fixture(autouse=True)
def one_thread() -> object:
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield None
    th.set_num_threads(before)


def test_labels_mark_the_decisions_just_before_a_collision() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0")
    pursuit = make_designator("pursuit", env)
    # find an episode that ends in a collision with the leader
    for seed in range(2_000_000, 2_000_040):
        obs, _ = env.reset(seed=seed)
        pursuit.reset(seed=seed)
        steps, hit = 0, False
        while True:
            obs, _, term, trunc, info = env.step(pursuit(obs))
            steps += 1
            if term or trunc:
                hit = bool(info["collision"])
                break
        if hit:
            break
    assert hit, "no collision episode among 40 seeds"
    data = collect_risk_labels(env, pursuit, episodes=1, seed0=seed, lookahead=2)
    assert len(data) == steps
    expected = np.zeros(steps)
    expected[-2:] = 1.0  # the last two decisions precede the contact
    np.testing.assert_array_equal(data.labels, expected)


def test_fit_separates_a_learnable_rule_and_reports_the_auc() -> None:
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (4000, 3)).astype(np.float32)
    labels = (obs[:, 0] + 0.2 * obs[:, 1] > 0.6).astype(np.float32)
    model = SafetyCritic(BOX, 3, base_index=1, hidden=(32,))
    history = fit_risk(model, RiskLabels(obs, labels), epochs=30, seed=0)
    assert history["validation_auc"] > 0.97
    assert min(history["validation"]) < 0.5 * history["validation"][0]


def test_switches_to_recovery_above_the_threshold_and_round_trips(tmp_path: Path) -> None:
    model = SafetyCritic(BOX, 4, base_index=1, recovery_index=0, threshold=0.5, hidden=(4,))
    with th.no_grad():
        for p in model.net.parameters():
            p.zero_()
        model.net[-1].bias.fill_(2.0)  # sigmoid(2) = 0.88: risky everywhere
    obs = np.zeros((2, 3), np.float32)
    assert model.predict(obs)[0].tolist() == [0, 0]
    model.threshold = 0.9
    assert model.predict(obs)[0].tolist() == [1, 1]
    model.save(tmp_path / "c.zip")
    again = SafetyCritic.load(tmp_path / "c.zip")
    assert again.threshold == 0.9 and again.recovery_index == 0
    np.testing.assert_array_equal(again.risk(obs), model.risk(obs))


def test_bad_arguments_are_errors() -> None:
    with pytest.raises(ValueError, match="threshold"):
        SafetyCritic(BOX, 3, base_index=1, threshold=1.0)
    with pytest.raises(ValueError, match="recovery_index"):
        SafetyCritic(BOX, 3, base_index=1, recovery_index=5)
    with pytest.raises(ValueError, match="0 or 1"):
        RiskLabels(np.zeros((2, 3), np.float32), np.array([0.5, 1.0], np.float32))
