"""Prototypes of fast paths for the batch simulator, measured against the committed code.

``ssmr bench fastpaths`` times :func:`ssmr_control.core.batch.simulate_batch` with each
proposed change swapped in, one at a time and all together, alternating the variants over
several rounds in one process, and checks that the final poses stay those of the committed
code. The figure is the best round (ns per robot-control-step): on a shared machine the
minimum is the measurement least disturbed by other work; the median is reported too. The changes are *proposals* for the owners of
``core/`` (see ``docs/benchmarks.md``); here they exist only for the duration of a
measurement (:func:`swapped`), and everything is restored afterwards, even on error.

Variants:

``chunk2048``
    ``simulate_batch(..., chunk=2048)`` instead of the default chunk.
``hypot->sqrt``
    ``sqrt(x*x + y*y)`` for ``ArrayOps.hypot`` (the laws) and for the path length in
    ``batch.py`` (``np.hypot`` there); numpy's ``hypot`` is several times slower per element.
``law cos/sin once``
    ``robust_law`` computing ``cos(eth)``, ``sin(eth)`` once instead of again in
    ``icr_error``.
``rk4 4 trig``
    RK4 of eq. 2 with the stage headings ``theta``, ``theta + dt w / 2``, ``theta + dt w``
    from angle addition: 4 trigonometric calls instead of 6.
"""

from __future__ import annotations

import contextlib
import statistics
import time
from typing import Any, Iterator, Sequence

import numpy as np

__all__ = ["VARIANTS", "swapped", "bench_fastpaths"]

VARIANTS: dict[str, tuple[str, ...]] = {
    "baseline": (),
    "chunk2048": ("chunk",),
    "hypot->sqrt": ("hypot",),
    "law cos/sin once": ("trig",),
    "rk4 4 trig": ("rk4",),
    "all": ("chunk", "hypot", "trig", "rk4"),
}
CHUNK = 2048


def _rk4_step_fast(x: Any, y: Any, theta: Any, v: Any, w: Any, x_icr: float, dt: float, ops: Any) -> tuple[Any, Any, Any]:
    """RK4 of eq. 2 with ``(v, w)`` held, as ``model.rk4_step``, stage headings by angle addition."""
    a = 0.5 * dt * w
    c0, s0 = ops.cos(theta), ops.sin(theta)
    ca, sa = ops.cos(a), ops.sin(a)
    c1 = c0 * ca - s0 * sa           # cos(theta + dt w / 2)
    s1 = s0 * ca + c0 * sa
    c2 = c1 * ca - s1 * sa           # cos(theta + dt w)
    s2 = s1 * ca + c1 * sa
    xw = x_icr * w
    cc = c0 + 4.0 * c1 + c2
    ss = s0 + 4.0 * s1 + s2
    sixth = dt / 6.0
    return x + sixth * (v * cc + xw * ss), y + sixth * (v * ss - xw * cc), theta + dt * w


def _robust_law_fast(ex: Any, ey: Any, eth: Any, p: Any, ops: Any) -> tuple[Any, Any]:
    """``laws.robust_law`` with the ICR-point error using the same ``cos/sin(eth)``."""
    from ssmr_control.core.laws import _lyapunov_polar

    c = ops.cos(eth)
    s = ops.sin(eth)
    px = ex + p.x_icr * (c - 1.0)
    py = ey + p.x_icr * s
    sgn = ops.where(-px * c - py * s >= 0.0, 1.0, -1.0)
    u, w = _lyapunov_polar(sgn * px, sgn * py, eth, c, s, p.k_rho, p.k_alpha, p.k_beta, ops)
    return sgn * u, w


def _sqrt_hypot(a: Any, b: Any) -> Any:
    return np.sqrt(a * a + b * b)


class _NumpyWithSqrtHypot:
    """numpy as seen by ``batch.py``, with ``hypot`` as :func:`_sqrt_hypot`."""

    def __getattr__(self, name: str) -> Any:
        return getattr(np, name)

    hypot = staticmethod(_sqrt_hypot)


@contextlib.contextmanager
def swapped(changes: Sequence[str]) -> Iterator[None]:
    """(Since b18bc16 the committed core includes these changes; the variants now measure
    the same code and show the speed-up that was taken.) Swap the named changes (``hypot``, ``trig``, ``rk4``) into the core; restore on exit."""
    from ssmr_control.core import _ops, batch, laws, model

    saved = (model.INTEGRATORS["rk4"], laws.LAWS["robust"], _ops.ArrayOps.__dict__["hypot"], batch.np)
    try:
        if "rk4" in changes:
            model.INTEGRATORS["rk4"] = _rk4_step_fast
        if "trig" in changes:
            laws.LAWS["robust"] = _robust_law_fast
        if "hypot" in changes:
            _ops.ArrayOps.hypot = staticmethod(_sqrt_hypot)
            batch.np = _NumpyWithSqrtHypot()  # type: ignore[assignment]
        yield
    finally:
        model.INTEGRATORS["rk4"], laws.LAWS["robust"] = saved[0], saved[1]
        setattr(_ops.ArrayOps, "hypot", saved[2])
        batch.np = saved[3]


def bench_fastpaths(n: int = 8192, t_sim: float = 1.0, rounds: int = 5, dt: float = 1e-3) -> dict[str, Any]:
    """Median ns per robot-step of each variant, speed-up over the baseline, pose agreement."""
    from ssmr_control.core.batch import DEFAULT_CHUNK, simulate_batch
    from ssmr_control.core.laws import make_law
    from ssmr_control.bench.simbench import start_poses

    if n < 1 or rounds < 1 or not t_sim > 0:
        raise ValueError("n, rounds and t_sim must be positive")
    law = make_law("robust")
    starts = start_poses(n)
    times: dict[str, list[float]] = {k: [] for k in VARIANTS}
    diff: dict[str, float] = {}
    ref = None
    for r in range(rounds):
        for name, changes in VARIANTS.items():
            chunk = CHUNK if "chunk" in changes else DEFAULT_CHUNK
            with swapped(changes):
                t0 = time.perf_counter()
                res = simulate_batch(law, starts, dt=dt, t_max=t_sim, chunk=chunk)
                wall = time.perf_counter() - t0
            steps = float(np.sum(np.rint(res.t_end / res.control_dt) + 1))
            times[name].append(wall / steps * 1e9)
            if r == 0:
                if ref is None:
                    ref = res
                diff[name] = max(float(np.max(np.abs(getattr(res, f) - getattr(ref, f)))) for f in ("x", "y", "theta"))
    base = min(times["baseline"])
    base_med = statistics.median(times["baseline"])
    return {
        "n": n, "t_sim_s": t_sim, "dt_s": dt, "rounds": rounds, "default_chunk": DEFAULT_CHUNK,
        "variants": {
            k: {"ns_per_step": min(v), "speedup": base / min(v),
                "median_ns_per_step": statistics.median(v), "median_speedup": base_med / statistics.median(v),
                "max_abs_pose_diff": diff[k], "rounds_ns": v}
            for k, v in times.items()
        },
    }
