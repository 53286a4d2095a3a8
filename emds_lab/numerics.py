"""The same floating-point code paths on every x86-64 CPU with AVX2, so that a seed gives
the same trial bit for bit on any machine.

Two libraries choose their code by the CPU they run on: OpenBLAS (numpy's and scipy's
BLAS and LAPACK) picks kernels per CPU family, and numpy picks AVX-512 loops for some
functions (``exp``, ``log``, ...) where the CPU has them. Their results differ in the last
bits, and a contact-rich PyBullet trial turns last bits into a different trial: without
the pin, the shipped teacher and demonstration samples regenerate differently on a CPU with
AVX-512 and on one without it, and each OpenBLAS kernel family an AVX2 CPU offers gives its
own numbers.

:func:`pin` sets, on an x86-64 CPU with AVX2 and FMA and unless already set,
``OPENBLAS_CORETYPE=Haswell`` and ``NPY_DISABLE_CPU_FEATURES`` to numpy's AVX-512 targets.
Both are read when numpy loads, so :func:`pin` acts in this process only if it runs before
numpy is imported, and it acts in every subprocess started after it (the sweeps' workers, the
teachers' runs). The command-line programs call it first thing (:mod:`emds_lab.cli.entry`);
importing :mod:`emds_lab` does not. A script that wants the trials of ``emds-lab`` bit for
bit starts with::

    from emds_lab.numerics import pin
    pin()          # before numpy, scipy or any emds_lab module that imports them
    import numpy as np

numba's kernel needs no pin (no fast-math: LLVM keeps IEEE results on every target; a 30-s
drill trial with the distance-field kernel compiled for ``NUMBA_CPU_NAME=generic`` and for
the host's AVX2 gave the same x, h and xdot_des bit for bit); PyBullet's wheel is built for
the SSE2 baseline.
``EMDS_LAB_NATIVE_NUMERICS=1`` keeps every library's own choice (faster large BLAS calls on
big CPUs; trials then may differ between machines). :func:`report` says what is in effect;
it goes into every run's log (the ``run`` metadata record).
"""

from __future__ import annotations

import os
import platform
import sys
from importlib import metadata
from typing import Any

#: The OpenBLAS kernel family every AVX2 CPU can run.
BLAS_CORE = "Haswell"
#: numpy's AVX-512 dispatch targets, by the naming of numpy >= 2.4 and of numpy before.
NUMPY_AVX512 = {"new": "X86_V4 AVX512_ICL AVX512_SPR",
                "old": "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX "
                       "AVX512_CNL AVX512_ICL AVX512_SPR"}
OPT_OUT = "EMDS_LAB_NATIVE_NUMERICS"
#: Whether numpy was already loaded when :func:`pin` ran (then the pin missed this process).
_NUMPY_BEFORE_PIN: list[bool] = []


def _cpu_flags() -> set[str]:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def _numpy_names() -> str:
    try:
        major, minor = (int(x) for x in metadata.version("numpy").split(".")[:2])
    except (metadata.PackageNotFoundError, ValueError):
        return NUMPY_AVX512["new"]
    return NUMPY_AVX512["new" if (major, minor) >= (2, 4) else "old"]


def pin() -> dict[str, str]:
    """Set the pinning variables (see the module docstring); returns those it set."""
    _NUMPY_BEFORE_PIN[:] = ["numpy" in sys.modules]
    if os.environ.get(OPT_OUT, "") not in ("", "0"):
        return {}
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return {}
    flags = _cpu_flags()
    if not {"avx2", "fma"} <= flags:
        return {}
    wanted = {"OPENBLAS_CORETYPE": BLAS_CORE, "NPY_DISABLE_CPU_FEATURES": _numpy_names()}
    done = {k: v for k, v in wanted.items() if k not in os.environ}
    os.environ.update(done)
    return done


def report() -> dict[str, Any]:
    """What is in effect in this process: the OpenBLAS kernel family of each loaded BLAS,
    numpy's enabled dispatch targets, and whether it matches the pin."""
    import numpy as np

    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    from threadpoolctl import threadpool_info

    cores = sorted({str(i.get("architecture")) for i in threadpool_info()
                    if i.get("internal_api") == "openblas"})
    simd = [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]
    avx512 = set(_numpy_names().split())
    pinned = (os.environ.get("OPENBLAS_CORETYPE") == BLAS_CORE and bool(cores)
              and all(c.lower() == BLAS_CORE.lower() for c in cores)
              and not any(name in avx512 for name in simd))
    return {"machine": platform.machine(), "numpy": np.__version__, "openblas_core": cores,
            "numpy_simd": simd, "pinned": pinned,
            "numpy_loaded_before_pin": bool(_NUMPY_BEFORE_PIN and _NUMPY_BEFORE_PIN[0])}
