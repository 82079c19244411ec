"""Ray itself: whether it is installed, the ``--address`` / ``--num-cpus`` options of the Ray
scripts and the connection to a cluster or a local Ray."""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass, field

__all__ = [
    "RAY_MISSING",
    "RayClusterArgs",
    "check_reachable",
    "init_ray",
    "parse_address",
    "require_ray",
]

RAY_MISSING = (
    "Ray is not installed in this Python ({python}): install the extra "
    "(pip install 'trajext-gym[ray]') or run `make setup-ray` and use .venv-ray/bin/python"
)


def require_ray() -> None:
    """``ValueError`` (one line naming the extra and ``make setup-ray``) when Ray is missing."""
    import importlib.util
    import sys

    if importlib.util.find_spec("ray") is None or importlib.util.find_spec("ray.rllib") is None:
        raise ValueError(RAY_MISSING.format(python=sys.executable))


def parse_address(address: str) -> tuple[str, int] | None:
    """``HOST:PORT`` / ``ray://HOST:PORT`` → (host, port); ``auto`` → None; else ValueError."""
    if address == "auto":
        return None
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--address must be HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    return host, int(port)


@dataclass
class RayClusterArgs:
    """The Ray options of ``train_rllib.py`` and ``sweep.py`` (their argument dataclasses
    inherit them; :meth:`check_cluster` is called by their ``__post_init__``)."""

    address: str | None = field(
        default=None,
        metadata={
            "help": "existing Ray cluster HOST:PORT, ray://HOST:PORT or auto "
            "(default: start a local Ray bound to 127.0.0.1)"
        },
    )
    num_cpus: int | None = field(
        default=None, metadata={"help": "CPUs of the local Ray (default: all; not with --address)"}
    )

    def check_cluster(self) -> None:
        """One-line ``ValueError`` for a bad ``--address`` or ``--num-cpus`` or both given."""
        if self.num_cpus is not None and self.num_cpus <= 0:
            raise ValueError(f"--num-cpus must be > 0, got {self.num_cpus}")
        if self.address is not None and self.num_cpus is not None:
            raise ValueError(
                "--num-cpus sizes a local Ray; an existing cluster (--address) has its own"
            )
        if self.address is not None:
            parse_address(self.address)


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """One TCP connection to the cluster's port, so a wrong ``--address`` fails in seconds."""
    target = parse_address(address)
    if target is None:
        return
    try:
        with socket.create_connection(target, timeout=timeout):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ValueError(f"cannot reach a Ray cluster at --address {address} ({reason})") from None


def init_ray(address: str | None, num_cpus: int | None = None) -> float:
    """Connect to ``address`` or start a local Ray bound to 127.0.0.1; returns the seconds taken.

    Raises:
        ValueError: Ray missing (naming the extra and ``make setup-ray``), or the cluster is
            unreachable.
    """
    require_ray()
    if address is not None:
        check_reachable(address)
    import ray

    start = time.perf_counter()
    try:
        if address is None:
            ray.init(
                _node_ip_address="127.0.0.1",
                include_dashboard=False,
                num_cpus=num_cpus,
                logging_level="warning",
            )
        else:
            ray.init(address=address, logging_level="warning")
    except (ConnectionError, RuntimeError) as exc:
        msg = " ".join(str(exc).split())[:300]
        raise ValueError(f"cannot connect to Ray at {address or 'a local node'} ({msg})") from None
    return time.perf_counter() - start
