#!/usr/bin/env bash
# make test-portable: the golden digests and the tests that compare implementations, once per
# BLAS kernel and numpy CPU-dispatch setting, all against the one set of recorded digests.
#   PYTHON  the interpreter (default .venv/bin/python)
#   TESTS   the pytest arguments (the Makefile's PORTABLE_TESTS)
# A setting the CPU cannot run (OpenBLAS's SkylakeX kernels without AVX-512) is skipped, named.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-.venv/bin/python}
: "${TESTS:?set TESTS to the pytest arguments, as make test-portable does}"
# numpy's AVX-512 targets (numpy 2.x names and 1.x names; unknown names are ignored), then
# everything above the baseline (AVX2, FMA3, ... too)
NO_AVX512="X86_V4 AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
BASELINE_ONLY="X86_V3 AVX AVX2 FMA3 F16C $NO_AVX512"
SETTINGS=(
  "OPENBLAS_CORETYPE="
  "OPENBLAS_CORETYPE=Haswell"
  "OPENBLAS_CORETYPE=SkylakeX"
  "OPENBLAS_CORETYPE=Zen"
  "NPY_DISABLE_CPU_FEATURES=$NO_AVX512"
  "NPY_DISABLE_CPU_FEATURES=$BASELINE_ONLY"
)
failed=()
for setting in "${SETTINGS[@]}"; do
  if [[ $setting == *SkylakeX* ]] && ! grep -qw avx512f /proc/cpuinfo; then
    echo "== $setting: skipped (this CPU has no AVX-512)"
    continue
  fi
  name=${setting%%=*}
  value=${setting#*=}
  echo "== ${name}=${value:-<unset>}"
  # shellcheck disable=SC2086
  if ! env -u OPENBLAS_CORETYPE -u NPY_DISABLE_CPU_FEATURES ${value:+"$name=$value"} \
      "$PYTHON" -m pytest -q -n 2 -p no:cacheprovider $TESTS; then
    failed+=("$setting")
  fi
done
if ((${#failed[@]})); then
  printf 'test-portable failed under: %s\n' "${failed[@]}" >&2
  exit 1
fi
echo "test-portable: the same digests under all ${#SETTINGS[@]} settings"
