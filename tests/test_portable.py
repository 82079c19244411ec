"""The helpers that keep CPU-dispatched numpy and BLAS off the episode path, and the import-time
checks of what the bit-for-bit promise rests on (``trajext_gym._portable``, ``_platform``)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from trajext_gym import _platform
from trajext_gym._portable import atan2, norm2, unit_vectors, weighted_sums


def test_unit_vectors_and_atan2_are_the_c_librarys() -> None:
    rng = np.random.default_rng(0)
    ang = rng.uniform(-10.0, 10.0, 500)
    u = unit_vectors(ang)
    assert u.shape == (500, 2) and u.dtype == np.float64
    assert u[:, 0].tolist() == [math.cos(a) for a in ang.tolist()]
    assert u[:, 1].tolist() == [math.sin(a) for a in ang.tolist()]
    y, x = rng.normal(size=(3, 40)), rng.normal(size=40)
    got = atan2(y, x)  # broadcast (3, 40) with (40,)
    assert got.shape == (3, 40)
    assert got.tolist() == [[math.atan2(a, b) for a, b in zip(r, x, strict=True)] for r in y]
    assert atan2(0.0, -1.0).shape == () and float(atan2(0.0, -1.0)) == math.pi


def test_norm2_is_sqrt_of_the_sum_of_squares_in_order() -> None:
    assert norm2([3.0, 4.0]) == 5.0
    rng = np.random.default_rng(1)
    for v in rng.normal(size=(200, 2)):
        assert norm2(v) == math.sqrt(v[0] * v[0] + v[1] * v[1])
    with pytest.raises(ValueError):
        norm2([1.0, 2.0, 3.0])


def test_weighted_sums_are_exactly_rounded_whatever_the_column_order() -> None:
    rng = np.random.default_rng(2)
    rows = rng.normal(size=(16, 33)) * 10.0 ** rng.integers(-8, 8, (16, 33))
    w = rng.uniform(0, 1, 33)
    got = weighted_sums(rows, w)
    assert got.tolist() == [math.fsum((r * w).tolist()) for r in rows]
    perm = rng.permutation(33)
    assert weighted_sums(rows[:, perm], w[perm]).tolist() == got.tolist()


def test_untested_versions_name_what_is_outside_the_tested_range() -> None:
    (np_old, np_new), (nb_old, _) = (
        _platform.TESTED_VERSIONS["numpy"],
        _platform.TESTED_VERSIONS["numba"],
    )
    inside = {"numpy": np_new + ".9", "numba": nb_old + ".0"}
    assert _platform.untested_versions(inside) == []
    major, minor = (int(x) for x in np_new.split("."))
    outside = {"numpy": f"{major}.{minor + 1}.0rc1", "numba": "0.1.0"}
    got = _platform.untested_versions(outside)
    assert len(got) == 2 and got[0].startswith(f"numpy {major}.{minor + 1}.0rc1 (tested {np_old}-")


def test_check_platform_warns_in_one_line_when_numba_uses_svml(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(_platform.numba.config, "USING_SVML", True)
    monkeypatch.setattr(_platform, "untested_versions", lambda: [])
    with pytest.warns(_platform.PortabilityWarning, match="NUMBA_DISABLE_INTEL_SVML=1") as rec:
        _platform.check_platform()
    assert len(rec) == 1 and "\n" not in str(rec[0].message)
    monkeypatch.setattr(_platform.numba.config, "USING_SVML", False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _platform.check_platform()  # the tested setting: silent


def test_importing_the_package_first_turns_numba_svml_off() -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_INTEL_SVML"}
    code = "import trajext_gym, numba, os; print(os.environ['NUMBA_DISABLE_INTEL_SVML'], numba.config.DISABLE_INTEL_SVML)"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["1", "1"]
