"""Reward terms: signs, weights, the stop exemption, terminal steps."""

from __future__ import annotations

import pytest

from trajext_gym.envs.config import LeaderFollowConfig, RewardWeights
from trajext_gym.envs.reward import REWARD_TERMS, StepOutcome, reward_terms

CFG = LeaderFollowConfig()


def _outcome(**kw: object) -> StepOutcome:
    base: dict[str, object] = dict(
        distance=CFG.follow_distance,
        rejected=False,
        at_rest=False,
        leader_standing=False,
        accel_jump=0.0,
        collision=False,
        leader_lost=False,
    )
    base.update(kw)
    return StepOutcome(**base)  # type: ignore[arg-type]


def test_a_perfect_step_earns_alive_plus_full_tracking() -> None:
    r = reward_terms(_outcome(), CFG)
    assert list(r) == list(REWARD_TERMS)
    assert r["alive"] == CFG.reward.alive and r["tracking"] == pytest.approx(CFG.reward.tracking)
    assert all(r[k] == 0.0 for k in REWARD_TERMS if k not in ("alive", "tracking"))


def test_stop_penalty_only_while_the_leader_moves() -> None:
    assert reward_terms(_outcome(at_rest=True), CFG)["stop"] == -CFG.reward.stop
    assert reward_terms(_outcome(at_rest=True, leader_standing=True), CFG)["stop"] == 0.0


def test_smoothness_is_normalised_and_capped() -> None:
    a_ref = CFG.v_max / CFG.dt
    half = reward_terms(_outcome(accel_jump=0.5 * a_ref), CFG)["smoothness"]
    assert half == pytest.approx(-0.5 * CFG.reward.smoothness)
    capped = reward_terms(_outcome(accel_jump=50 * a_ref), CFG)["smoothness"]
    assert capped == pytest.approx(-CFG.reward.smoothness)


@pytest.mark.parametrize("kind", ["collision", "leader_lost"])
def test_terminal_steps_lose_alive_and_tracking_and_pay_the_penalty(kind: str) -> None:
    r = reward_terms(_outcome(**{kind: True}), CFG)
    assert r["alive"] == 0.0 and r["tracking"] == 0.0
    assert r[kind] == -getattr(CFG.reward, kind)


def test_worst_non_terminal_step_is_not_negative_with_any_valid_weights() -> None:
    w = RewardWeights(alive=0.5, rejection=0.3, stop=0.15, smoothness=0.05)
    cfg = LeaderFollowConfig(reward=w)
    worst = _outcome(distance=100.0, rejected=True, at_rest=True, accel_jump=10.0)
    assert sum(reward_terms(worst, cfg).values()) >= 0.0
