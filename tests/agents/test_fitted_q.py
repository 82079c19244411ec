"""Fitted Monte-Carlo Q: targets from branched rollouts, the fit, the decision rule, persistence."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import trajext_gym  # noqa: F401
from agents.fitted_q import FittedQ, QTargets, collect_q_targets, fit_q
from agents.learned import ResidualWaypointChoice

BOX = gym.spaces.Box(-2.0, 2.0, (3,), np.float32)


@pytest.fixture(autouse=True)
def one_thread() -> object:
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield None
    th.set_num_threads(before)


def test_targets_are_the_rollout_returns_and_leave_the_episode_unchanged() -> None:
    env = gym.make("TrajExt/LeaderFollow-v0", max_episode_steps=12)
    grid = ResidualWaypointChoice(env, n_directions=4, radii=(0.3,))
    data, summary = collect_q_targets(env, grid, episodes=1, seed0=5, horizon=2, oracle_mix=0.0)
    assert len(data) == summary["states"] > 0 and data.values.shape[1] == grid.action_space.n
    # with oracle_mix=0 the behaviour is pursuit: the same return as pursuit played directly
    from agents import make_designator
    from agents.evaluation import run_episode

    plain = gym.make("TrajExt/LeaderFollow-v0", max_episode_steps=12)
    expected = run_episode(plain, make_designator("pursuit", plain), 5)["return"]
    assert summary["behaviour_mean_return"] == pytest.approx(expected)
    # the first state's value of pursuit's own candidate is that candidate's rollout
    env2 = gym.make("TrajExt/LeaderFollow-v0", max_episode_steps=12)
    obs, _ = env2.reset(seed=5)
    pursuit = make_designator("pursuit", env2)
    total, weight = 0.0, 1.0
    for _ in range(3):  # the candidate's step + horizon 2
        obs, reward, terminated, _, _ = env2.step(pursuit(obs))
        total += weight * float(reward)
        weight *= 0.95
        if terminated:
            break
    assert data.values[0, grid.base_index] == pytest.approx(total)


def test_fit_learns_a_known_value_function() -> None:
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (2000, 3)).astype(np.float32)
    values = np.stack([obs[:, 0] * 10, obs[:, 1] * 10 + 1, -obs[:, 2] * 10], axis=1)
    model = FittedQ(BOX, 3, base_index=1, hidden=(64, 64))
    history = fit_q(model, QTargets(obs, values.astype(np.float64)), epochs=40, seed=0)
    assert min(history["validation"]) < 0.05 * history["validation"][0]
    test = rng.uniform(-1, 1, (200, 3)).astype(np.float32)
    truth = np.stack([test[:, 0] * 10, test[:, 1] * 10 + 1, -test[:, 2] * 10], axis=1)
    assert np.mean(np.abs(model.values(test) - truth)) < 1.0


def test_decision_keeps_the_base_unless_beaten_by_the_margin(tmp_path: Path) -> None:
    model = FittedQ(BOX, 3, base_index=1, hidden=(8,))
    with th.no_grad():
        last = model.net.body[-1]
        for p in model.net.parameters():
            p.zero_()
        last.bias.copy_(th.tensor([2.0, 1.5, 0.0]))  # candidate 0 is worth 0.5 more
    obs = np.zeros((1, 3), np.float32)
    model.margin = 0.4
    assert model.predict(obs)[0].tolist() == [0]
    model.margin = 0.6
    assert model.predict(obs)[0].tolist() == [1]
    model.save(tmp_path / "q.zip")
    again = FittedQ.load(tmp_path / "q.zip")
    assert again.margin == 0.6 and again.base_index == 1
    np.testing.assert_array_equal(again.values(obs), model.values(obs))


def test_bad_arguments_are_errors() -> None:
    with pytest.raises(ValueError, match="base_index"):
        FittedQ(BOX, 3, base_index=3)
    with pytest.raises(ValueError, match="margin"):
        FittedQ(BOX, 3, base_index=0, margin=-1.0)
    with pytest.raises(ValueError, match="pair up"):
        QTargets(np.zeros((2, 3), np.float32), np.zeros((3, 2)))


def test_residual_choice_records_its_own_constructor_arguments() -> None:
    """gymnasium re-creates wrappers from their recorded arguments (``env.spec``): the residual
    choice must record its ``base`` and grid, not only its parent's."""
    import gymnasium

    from agents.learned import ResidualWaypointChoice

    env = ResidualWaypointChoice(
        gymnasium.make("TrajExt/LeaderFollow-v0"), base="pursuit", n_directions=4, radii=(0.3,)
    )
    assert env._saved_kwargs == {  # (gymnasium's RecordConstructorArgs attribute)
        "base": "pursuit",
        "n_directions": 4,
        "radii": (0.3,),
        "include_none": True,
    }
    remade = gymnasium.make(env.spec)
    assert isinstance(remade, ResidualWaypointChoice) and remade.base_name == "pursuit"
