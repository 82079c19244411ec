"""A learned safety critic that tells pursuit when to brake (Recovery-RL style shielding).

Recovery RL (Thananjeyan et al., 2021) learns a safety critic — the probability that the task
policy runs into a constraint violation soon — and hands control to a recovery policy when that
risk exceeds a threshold. Here the task policy is ``pursuit``, the violation is contact with the
leader (most of pursuit's episodes that end early end that way), and the recovery action is
Algorithm 1's plainest one: NONE, come to rest at the anchor.

1. **labels** (:func:`collect_risk_labels`): episodes of the base designator; each decision's
   observation is labelled 1 when a collision follows within ``lookahead`` decisions.
2. **fit** (:func:`fit_risk`): an MLP classifier ``observation → P(collision soon)`` (binary
   cross-entropy, inputs standardised with the data's mean and std), keeping the epoch with the
   best held-out loss.
3. **act** (:class:`SafetyCritic`): on the candidate grid of
   :class:`~agents.learned.ResidualWaypointChoice`, pursuit's own waypoint unless the predicted
   risk exceeds ``threshold``, then NONE. The designator reads the observation only.

Measured while designing it (100 validation episodes, ``evaluate.py --seed 5``): the classifier's
held-out ROC AUC for "a collision within 2 decisions under pursuit" was 0.95 from the observation,
and adding three decisions of leader history did not raise it.

:class:`SafetyCritic` quacks like a Stable-Baselines3 model where ``agents.learned`` needs it
(``save``/``load``, ``predict``, spaces, ``num_timesteps``), so it is saved as a model bundle
(algorithm ``safety_critic``) and evaluated like every other learned designator.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from numpy.typing import NDArray

from agents import _supervised

__all__ = ["RiskLabels", "RiskModel", "SafetyCritic", "collect_risk_labels", "fit_risk"]


class RiskLabels:
    """Observations ``(N, obs_dim)`` float32 with labels ``(N,)`` float32 in {0, 1}."""

    def __init__(self, obs: NDArray[np.float32], labels: NDArray[np.float32]) -> None:
        if obs.ndim != 2 or labels.shape != (obs.shape[0],):
            raise ValueError(f"obs {obs.shape} and labels {labels.shape} do not pair up")
        if not np.all((labels == 0) | (labels == 1)):
            raise ValueError("labels must be 0 or 1")
        self.obs = obs
        self.labels = labels

    def __len__(self) -> int:
        return int(self.obs.shape[0])


def collect_risk_labels(
    env: gym.Env, designator: Any, *, episodes: int, seed0: int, lookahead: int = 2
) -> RiskLabels:
    """Play ``episodes`` episodes of ``designator`` (reset seeds ``seed0 + i``); label each
    decision 1 if ``info["collision"]`` comes within the next ``lookahead`` steps."""
    if not isinstance(lookahead, int) or lookahead < 1:
        raise ValueError(f"lookahead must be an int >= 1, got {lookahead!r}")
    obs_rows: list[NDArray[np.float32]] = []
    labels: list[float] = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed0 + i)
        designator.reset(seed=seed0 + i)
        episode: list[NDArray[np.float32]] = []
        hit: int | None = None
        while True:
            episode.append(np.asarray(obs, dtype=np.float32))
            obs, _, terminated, truncated, info = env.step(designator(obs, env))
            if info["collision"]:
                hit = len(episode)  # the decision index after which the contact happened + 1
            if terminated or truncated:
                break
        for j in range(len(episode)):
            labels.append(1.0 if hit is not None and 0 < hit - j <= lookahead else 0.0)
        obs_rows.extend(episode)
    return RiskLabels(np.stack(obs_rows), np.asarray(labels, dtype=np.float32))


class RiskModel(_supervised.SupervisedModel):
    """``P(collision soon | observation)``: an MLP classifier on standardised observations.

    The risk part of :class:`SafetyCritic` and of a model bundle's shield (``agents.shield``);
    saved as a zip with ``settings.json`` and ``weights.pt`` (``agents._supervised``).

    Args:
        observation_space: the env's observation space (Box).
        hidden: hidden layer widths.
        seed: torch seed of the initial weights.
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        *,
        hidden: tuple[int, ...] = (128, 128),
        seed: int = 0,
    ) -> None:
        self.observation_space = observation_space
        self.hidden = tuple(int(h) for h in hidden)
        dim = int(np.prod(observation_space.shape))
        th.manual_seed(seed)
        self.net = _supervised.mlp(dim, 1, self.hidden)
        self.mean = np.zeros(dim, dtype=np.float32)
        self.std = np.ones(dim, dtype=np.float32)
        self.num_timesteps = 0

    def risk(self, obs: NDArray[np.floating]) -> NDArray[np.float64]:
        """Predicted probabilities ``(N,)`` for raw observations ``(N, obs_dim)``."""
        x = (np.atleast_2d(np.asarray(obs, dtype=np.float32)) - self.mean) / self.std
        with th.no_grad():
            logits = self.net(th.as_tensor(x, dtype=th.float32)).squeeze(1)
        return th.sigmoid(logits).numpy().astype(np.float64)

    def settings(self) -> dict[str, Any]:
        return {"hidden": list(self.hidden)}

    @classmethod
    def from_settings(cls, space: gym.spaces.Box, s: dict[str, Any]) -> RiskModel:
        return cls(space, hidden=tuple(s["hidden"]))


class SafetyCritic(RiskModel):
    """The switch of the module docstring: the base's waypoint, or the recovery candidate when
    the predicted risk (:class:`RiskModel`) exceeds ``threshold``.

    Args:
        observation_space: the env's observation space (Box).
        n_candidates: size of the candidate grid (``Discrete(n)`` action space).
        base_index: index of the base designator's own waypoint in the grid.
        recovery_index: index of the recovery candidate (NONE).
        threshold: risk above which the recovery candidate is taken.
        hidden: hidden layer widths.
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        n_candidates: int,
        base_index: int,
        recovery_index: int = 0,
        *,
        threshold: float = 0.2,
        hidden: tuple[int, ...] = (128, 128),
        seed: int = 0,
    ) -> None:
        for name, index in (("base_index", base_index), ("recovery_index", recovery_index)):
            if not 0 <= index < n_candidates:
                raise ValueError(f"{name} {index} outside [0, {n_candidates})")
        if not 0.0 < threshold < 1.0:
            raise ValueError(f"threshold must be in (0, 1), got {threshold}")
        super().__init__(observation_space, hidden=hidden, seed=seed)
        self.action_space = gym.spaces.Discrete(n_candidates)
        self.base_index = int(base_index)
        self.recovery_index = int(recovery_index)
        self.threshold = float(threshold)

    def predict(
        self, obs: NDArray[np.floating], deterministic: bool = True, **_: Any
    ) -> tuple[NDArray[np.int64], None]:
        """Indices ``(N,)``: the base's waypoint, or the recovery candidate when risky."""
        risky = self.risk(obs) > self.threshold
        return np.where(risky, self.recovery_index, self.base_index).astype(np.int64), None

    def settings(self) -> dict[str, Any]:
        return {
            "n_candidates": int(self.action_space.n),
            "base_index": self.base_index,
            "recovery_index": self.recovery_index,
            "threshold": self.threshold,
            "hidden": list(self.hidden),
        }

    @classmethod
    def from_settings(cls, space: gym.spaces.Box, s: dict[str, Any]) -> SafetyCritic:
        return cls(
            space,
            s["n_candidates"],
            s["base_index"],
            s["recovery_index"],
            threshold=s["threshold"],
            hidden=tuple(s["hidden"]),
        )


def fit_risk(
    model: RiskModel,
    data: RiskLabels,
    *,
    epochs: int = 25,
    batch_size: int = 256,
    lr: float = 1e-3,
    weight_decay: float = 1e-4,
    validation: float = 0.1,
    seed: int = 0,
) -> dict[str, Any]:
    """Fit ``model``'s classifier on ``data`` (binary cross-entropy), keeping the epoch with the
    lowest held-out loss; returns per-epoch losses and the held-out ROC AUC of the kept epoch
    (Mann–Whitney U, ``scipy.stats``)."""
    from scipy.stats import mannwhitneyu

    def bce(logits: th.Tensor, y: th.Tensor) -> th.Tensor:
        return th.nn.functional.binary_cross_entropy_with_logits(logits.squeeze(1), y)

    history, model.mean, model.std, val = _supervised.fit(
        model.net, data.obs, data.labels, bce, epochs=epochs, batch_size=batch_size, lr=lr,
        weight_decay=weight_decay, validation=validation, seed=seed,
    )  # fmt: skip
    n, n_val = len(data), val.size
    history["validation_auc"] = None
    labels = data.labels[val]
    if n_val and 0 < labels.sum() < labels.size:
        scores = model.risk(data.obs[val])
        u = mannwhitneyu(scores[labels == 1], scores[labels == 0]).statistic
        history["validation_auc"] = float(u / ((labels == 1).sum() * (labels == 0).sum()))
    model.num_timesteps = n
    return history
