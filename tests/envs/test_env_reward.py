"""Reward terms: one table of names, signs, weights, the stop exemption, terminal steps."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np
import pytest

from trajext_gym.envs import LeaderFollowEnv
from trajext_gym.envs.config import LeaderFollowConfig, RewardWeights
from trajext_gym.envs.reward import (
    REWARD_TERMS,
    step_terms,
    unweighted_terms,
    weight_values,
    weighted_terms,
)

CFG = LeaderFollowConfig()


def _terms(cfg: LeaderFollowConfig = CFG, **kw: Any) -> dict[str, float]:
    """The weighted terms of a step that, by default, is perfect (at the follow distance)."""
    facts: dict[str, Any] = dict(
        distance=cfg.follow_distance,
        rejected=False,
        at_rest=False,
        leader_standing=False,
        accel_jump=0.0,
        collision=False,
        leader_lost=False,
    )
    facts.update(kw)
    return weighted_terms(unweighted_terms(cfg, **facts), cfg.reward)


def test_the_terms_the_weights_and_the_docstring_name_the_same_things() -> None:
    assert REWARD_TERMS == tuple(f.name for f in fields(RewardWeights))
    assert tuple(_terms()) == REWARD_TERMS
    rewards_doc = (LeaderFollowEnv.__doc__ or "").split("## Rewards")[1].split("##")[0]
    for name in REWARD_TERMS:
        assert f"``{name}``" in rewards_doc, name
    kinds = {f.name: f.metadata["kind"] for f in fields(RewardWeights)}
    assert set(kinds.values()) == {"bonus", "penalty", "terminal"}


def test_a_perfect_step_earns_alive_plus_full_tracking() -> None:
    r = _terms()
    assert r["alive"] == CFG.reward.alive and r["tracking"] == pytest.approx(CFG.reward.tracking)
    assert all(r[k] == 0.0 for k in REWARD_TERMS if k not in ("alive", "tracking"))


def test_the_reward_is_the_weighted_sum_of_the_unweighted_terms() -> None:
    w = RewardWeights(alive=0.5, tracking=2.0, rejection=0.2, stop=0.1, smoothness=0.1)
    cfg = LeaderFollowConfig(reward=w)
    raw = unweighted_terms(
        cfg,
        distance=1.7,
        rejected=True,
        at_rest=True,
        leader_standing=False,
        accel_jump=0.05,
        collision=False,
        leader_lost=False,
    )
    assert all(-1.0 <= v <= 1.0 for v in raw.values())
    weighted = weighted_terms(raw, w)
    assert weighted == {k: getattr(w, k) * raw[k] for k in REWARD_TERMS}
    assert weighted["rejection"] == -0.2 and weighted["stop"] == -0.1


def test_tracking_peaks_at_the_follow_distance() -> None:
    d = np.linspace(0.0, 5.0, 501)
    s = np.array([_terms(distance=float(x))["tracking"] for x in d])
    assert d[np.argmax(s)] == pytest.approx(CFG.follow_distance)
    assert np.all((s >= 0.0) & (s <= CFG.reward.tracking))


def test_stop_penalty_only_while_the_leader_moves() -> None:
    assert _terms(at_rest=True)["stop"] == -CFG.reward.stop
    assert _terms(at_rest=True, leader_standing=True)["stop"] == 0.0


def test_smoothness_is_normalised_and_capped() -> None:
    a_ref = CFG.v_max / CFG.dt
    half = _terms(accel_jump=0.5 * a_ref)["smoothness"]
    assert half == pytest.approx(-0.5 * CFG.reward.smoothness)
    capped = _terms(accel_jump=50 * a_ref)["smoothness"]
    assert capped == pytest.approx(-CFG.reward.smoothness)


@pytest.mark.parametrize("kind", ["collision", "leader_lost"])
def test_terminal_steps_lose_alive_and_tracking_and_pay_the_penalty(kind: str) -> None:
    r = _terms(**{kind: True})
    assert r["alive"] == 0.0 and r["tracking"] == 0.0
    assert r[kind] == -getattr(CFG.reward, kind)


def test_worst_non_terminal_step_is_not_negative_with_any_valid_weights() -> None:
    w = RewardWeights(alive=0.5, rejection=0.3, stop=0.15, smoothness=0.05)
    cfg = LeaderFollowConfig(reward=w)
    worst = _terms(cfg, distance=100.0, rejected=True, at_rest=True, accel_jump=10.0)
    assert sum(worst.values()) >= 0.0


def test_the_alive_invariant_names_every_per_step_penalty() -> None:
    with pytest.raises(
        ValueError, match=r"reward\.rejection \+ reward\.stop \+ reward\.smoothness"
    ):
        RewardWeights(alive=0.1, rejection=0.1, stop=0.1, smoothness=0.0)


def test_the_steps_one_pass_terms_are_the_weighted_unweighted_terms_bit_for_bit() -> None:
    """The env's step calls ``step_terms`` with the weights as a tuple; it must give exactly
    ``weighted_terms(unweighted_terms(...))`` (the documented definition)."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        weights = {f.name: float(rng.uniform(0.0, 5.0)) for f in fields(RewardWeights)}
        weights["alive"] += 15.0  # (the validated invariant: alive >= the penalties' sum)
        w = RewardWeights(**weights)
        cfg = LeaderFollowConfig(reward=w, track_sigma=float(rng.uniform(0.1, 2.0)))
        flags = rng.random(5) < 0.5
        facts: dict[str, Any] = dict(
            distance=float(rng.uniform(0.0, 8.0)),
            rejected=bool(flags[0]),
            at_rest=bool(flags[1]),
            leader_standing=bool(flags[2]),
            accel_jump=float(rng.uniform(0.0, 1.0)) * (rng.random() < 0.7),
            collision=bool(flags[3]),
            leader_lost=bool(flags[4]),
        )
        want = weighted_terms(unweighted_terms(cfg, **facts), w)
        got = step_terms(cfg, weight_values(w), *facts.values())
        assert list(got) == list(want) == list(REWARD_TERMS)
        assert [np.float64(v).tobytes() for v in got.values()] == [
            np.float64(v).tobytes() for v in want.values()
        ]
