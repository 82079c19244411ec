"""What the bit-for-bit promise rests on, checked once when the compiled kernels are imported.

An episode is a function of its seed and actions made of IEEE ``+ - * /`` and ``sqrt`` in a
fixed order and of the C library's ``sin``, ``cos``, ``atan2``, ``exp``, ... (numba kernels
and ``math``; the extension maps are exact rationals rounded once, see ``core.solver``). No
BLAS call and no CPU-dispatched numpy ufunc is on an episode's path, so the kernel OpenBLAS
picks (``OPENBLAS_CORETYPE``) and numpy's SIMD dispatch (``NPY_DISABLE_CPU_FEATURES``) change
nothing (``make test-portable`` checks it). What remains machine-dependent is checked here:

* **numba's Intel SVML.** With the ``icc_rt`` package installed, numba vectorises loops of
  transcendental functions with SVML, whose results differ from the C library's. Importing
  ``trajext_gym`` before numba sets ``NUMBA_DISABLE_INTEL_SVML=1`` (unless already set); if
  SVML is on anyway, a :class:`PortabilityWarning` says so.
* **Versions.** The promise was tested with the numpy and numba versions in
  :data:`TESTED_VERSIONS` (``major.minor``, oldest and newest); outside them a
  :class:`PortabilityWarning` says that the episodes may differ from the published digests in
  the last bits. Nothing is capped: another version still gives the same episode for the same
  seed on one machine.

The C library is the platform's own: the digests were recorded on Linux x86-64 with glibc.
"""

from __future__ import annotations

import warnings

import numba
import numpy as np

__all__ = ["TESTED_VERSIONS", "PortabilityWarning", "check_platform", "untested_versions"]

#: package → (oldest, newest) ``major.minor`` on which the golden digests were checked
TESTED_VERSIONS: dict[str, tuple[str, str]] = {
    "numpy": ("1.26", "2.4"),
    "numba": ("0.68", "0.68"),
}


class PortabilityWarning(UserWarning):
    """Episodes may differ in the last bits from those recorded on the tested platform."""


def _minor(version: str) -> tuple[int, int]:
    parts = version.split(".")
    return int(parts[0]), int("".join(ch for ch in parts[1] if ch.isdigit()) or 0)


def untested_versions(installed: dict[str, str] | None = None) -> list[str]:
    """``"numpy 3.0 (tested 1.26-2.4)"`` for each package outside :data:`TESTED_VERSIONS`."""
    found = installed or {"numpy": np.__version__, "numba": numba.__version__}
    out = []
    for name, (oldest, newest) in TESTED_VERSIONS.items():
        if not _minor(oldest) <= _minor(found[name]) <= _minor(newest):
            out.append(f"{name} {found[name]} (tested {oldest}-{newest})")
    return out


def check_platform() -> None:
    """Warn (:class:`PortabilityWarning`, one line each) about what breaks the promise."""
    if getattr(numba.config, "USING_SVML", False):
        warnings.warn(
            "trajext_gym: numba uses Intel SVML, so compiled kernels may differ in the last bit "
            "from other machines; set NUMBA_DISABLE_INTEL_SVML=1 before importing numba",
            PortabilityWarning,
            stacklevel=2,
        )
    untested = untested_versions()
    if untested:
        warnings.warn(
            "trajext_gym: bit-for-bit episodes are untested with " + ", ".join(untested),
            PortabilityWarning,
            stacklevel=2,
        )
