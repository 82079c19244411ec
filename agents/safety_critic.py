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

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from numpy.typing import NDArray

__all__ = ["RiskLabels", "SafetyCritic", "collect_risk_labels", "fit_risk"]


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


def _mlp(width: int, hidden: tuple[int, ...]) -> th.nn.Sequential:
    layers: list[th.nn.Module] = []
    for h in hidden:
        layers += [th.nn.Linear(width, h), th.nn.ReLU()]
        width = h
    layers.append(th.nn.Linear(width, 1))
    return th.nn.Sequential(*layers)


class SafetyCritic:
    """``P(collision soon | observation)`` and the switch of the module docstring.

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
        self.observation_space = observation_space
        self.action_space = gym.spaces.Discrete(n_candidates)
        self.base_index = int(base_index)
        self.recovery_index = int(recovery_index)
        self.threshold = float(threshold)
        self.hidden = tuple(int(h) for h in hidden)
        dim = int(np.prod(observation_space.shape))
        th.manual_seed(seed)
        self.net = _mlp(dim, self.hidden)
        self.mean = np.zeros(dim, dtype=np.float32)
        self.std = np.ones(dim, dtype=np.float32)
        self.num_timesteps = 0

    def risk(self, obs: NDArray[np.floating]) -> NDArray[np.float64]:
        """Predicted probabilities ``(N,)`` for raw observations ``(N, obs_dim)``."""
        x = (np.atleast_2d(np.asarray(obs, dtype=np.float32)) - self.mean) / self.std
        with th.no_grad():
            logits = self.net(th.as_tensor(x, dtype=th.float32)).squeeze(1)
        return th.sigmoid(logits).numpy().astype(np.float64)

    def predict(
        self, obs: NDArray[np.floating], deterministic: bool = True, **_: Any
    ) -> tuple[NDArray[np.int64], None]:
        """Indices ``(N,)``: the base's waypoint, or the recovery candidate when risky."""
        risky = self.risk(obs) > self.threshold
        return np.where(risky, self.recovery_index, self.base_index).astype(np.int64), None

    def set_random_seed(self, seed: int) -> None:
        """Nothing is random at run time (the decision is deterministic)."""

    def save(self, path: str | Path) -> None:
        """A zip with ``settings.json`` and the weights (``agents.bundle`` hashes it)."""
        settings = {
            "obs_low": self.observation_space.low.tolist(),
            "obs_high": self.observation_space.high.tolist(),
            "n_candidates": int(self.action_space.n),
            "base_index": self.base_index,
            "recovery_index": self.recovery_index,
            "threshold": self.threshold,
            "hidden": list(self.hidden),
            "mean": self.mean.tolist(),
            "std": self.std.tolist(),
            "num_timesteps": self.num_timesteps,
        }
        buffer = io.BytesIO()
        th.save(self.net.state_dict(), buffer)
        p = Path(path)
        if p.suffix != ".zip":
            p = p.with_name(p.name + ".zip")
        with zipfile.ZipFile(p, "w") as zf:
            zf.writestr("settings.json", json.dumps(settings))
            zf.writestr("weights.pt", buffer.getvalue())

    @classmethod
    def load(cls, path: str | Path, device: str = "cpu", **_: Any) -> SafetyCritic:
        with zipfile.ZipFile(path) as zf:
            s = json.loads(zf.read("settings.json"))
            weights = zf.read("weights.pt")
        space = gym.spaces.Box(
            np.asarray(s["obs_low"], dtype=np.float32), np.asarray(s["obs_high"], dtype=np.float32)
        )
        model = cls(
            space,
            s["n_candidates"],
            s["base_index"],
            s["recovery_index"],
            threshold=s["threshold"],
            hidden=tuple(s["hidden"]),
        )
        state = th.load(io.BytesIO(weights), map_location=device, weights_only=True)
        model.net.load_state_dict(state)
        model.mean = np.asarray(s["mean"], dtype=np.float32)
        model.std = np.asarray(s["std"], dtype=np.float32)
        model.num_timesteps = int(s["num_timesteps"])
        return model


def fit_risk(
    model: SafetyCritic,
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

    rng = np.random.default_rng(seed)
    th.manual_seed(seed)
    n = len(data)
    order = rng.permutation(n)
    n_val = round(validation * n)
    val, train = order[:n_val], order[n_val:]
    model.mean = data.obs[train].mean(axis=0).astype(np.float32)
    model.std = (data.obs[train].std(axis=0) + 1e-3).astype(np.float32)
    x = th.as_tensor((data.obs - model.mean) / model.std, dtype=th.float32)
    y = th.as_tensor(data.labels, dtype=th.float32)
    opt = th.optim.Adam(model.net.parameters(), lr=lr, weight_decay=weight_decay)
    loss_fn = th.nn.functional.binary_cross_entropy_with_logits
    history: dict[str, Any] = {"train": [], "validation": []}
    best, best_state = np.inf, None
    for _ in range(epochs):
        model.net.train()
        perm = rng.permutation(train)
        total = 0.0
        for lo in range(0, perm.size, batch_size):
            idx = th.as_tensor(perm[lo : lo + batch_size])
            loss = loss_fn(model.net(x[idx]).squeeze(1), y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.item()) * idx.numel()
        model.net.eval()
        history["train"].append(total / max(train.size, 1))
        if n_val:
            with th.no_grad():
                v = float(loss_fn(model.net(x[val]).squeeze(1), y[val]).item())
            history["validation"].append(v)
            if v < best:
                best = v
                best_state = {k: t.clone() for k, t in model.net.state_dict().items()}
    if best_state is not None:
        model.net.load_state_dict(best_state)
    history["validation_auc"] = None
    labels = data.labels[val]
    if n_val and 0 < labels.sum() < labels.size:
        scores = model.risk(data.obs[val])
        u = mannwhitneyu(scores[labels == 1], scores[labels == 0]).statistic
        history["validation_auc"] = float(u / ((labels == 1).sum() * (labels == 0).sum()))
    model.num_timesteps = n
    return history
