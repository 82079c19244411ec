"""Property tests: invariants of any action sequence (small budgets)."""

from __future__ import annotations

import gymnasium
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import trajext_gym  # noqa: F401
from trajext_gym.core.extender import ExtenderState
from trajext_gym.envs import REWARD_TERMS

component = st.floats(-1.5, 1.5, allow_nan=False, width=32)
actions = st.lists(st.tuples(component, component), min_size=1, max_size=12)

ENV = gymnasium.make("TrajExt/LeaderFollow-v0")
RAW = ENV.unwrapped


@settings(max_examples=25)
@given(st.integers(0, 2**16), actions)
def test_any_action_sequence_keeps_the_invariants(
    seed: int, seq: list[tuple[float, float]]
) -> None:
    obs, _ = ENV.reset(seed=seed)
    assert RAW.observation_space.contains(obs)
    for a in seq:
        ext = RAW.extender
        t0, prev = ext.t, ext.current_segment
        act = np.array(a, dtype=np.float32)
        predicted = RAW.check_waypoint(act)
        obs, reward, term, trunc, info = ENV.step(act)
        assert RAW.observation_space.contains(obs)
        assert set(info["rewards"]) == set(REWARD_TERMS)
        assert np.isclose(reward, sum(info["rewards"].values()))
        assert info["accepted"] == predicted.ok
        assert info["cost"] == (1.0 if info["restriction_failed"] or info["collision"] else 0.0)
        assert info["costs"] == {
            "contact": float(info["collision"]),
            "rejection": float(info["restriction_failed"]),
            "stop": float(info["voluntary_stop"]),
        }
        assert (reward >= 0.0) or term
        seg = ext.current_segment
        if info["accepted"]:
            # C1 at the junction with what the robot was doing (at rest before a restart)
            p_before = prev.position(min(t0, prev.t_end)) if prev is not None else seg.position(t0)
            v_before = prev.velocity(t0) if prev is not None and t0 < prev.t_end else np.zeros(2)
            np.testing.assert_allclose(seg.position(t0), p_before, atol=1e-9)
            np.testing.assert_allclose(seg.velocity(t0), v_before, atol=1e-9)
            assert ext.restrictions.check(seg).ok
            assert RAW.world.sweep(seg) is None
        if info["stopped"]:
            assert ext.state is ExtenderState.STOP
            np.testing.assert_allclose(RAW.extender.velocity(ext.t), 0.0, atol=1e-12)
            np.testing.assert_allclose(RAW.robot_position, ext.stop_position, atol=1e-12)
        if term or trunc:
            break


def test_unstable_min_norm_configuration_is_refused() -> None:
    """min-norm with spare coefficients amplifies the chain (spectral radius > 1): refused."""
    import gymnasium as gym
    import pytest

    from trajext_gym.core import ExtensionSolver

    assert ExtensionSolver(n=6, m=2, dt=2.0).spectral_radius > 1.0  # the premise
    with pytest.raises(ValueError, match="unstable"):
        gym.make("TrajExt/LeaderFollow-v0", n=6)
    # the same degree with a physically meaningful objective is fine
    env = gym.make("TrajExt/LeaderFollow-v0", n=6, objective="min-jerk")
    env.reset(seed=0)
    env.close()


def test_impossible_solver_parameters_name_the_problem() -> None:
    import gymnasium as gym
    import pytest

    with pytest.raises(ValueError, match="constraint rows: need n >= 4"):
        gym.make("TrajExt/LeaderFollow-v0", n=2)
