"""Certified search for the first time a smooth function reaches a bound.

Used for the impacts of a flight (Θ reaching Θ_r1 or Θ_r2) and for the end of a contact (the
pushing moment reaching zero).  Nothing here samples and hopes: every step is backed by a
bound on a higher derivative over the step, so no crossing can be missed, grazing ones included:

1. *clear*: ``g + g' h - M2 h²/2 > 0`` for every constraint ``g`` ⇒ no crossing in the step;
2. *monotone*: ``|f'| - |f''| h - M3 h²/2 > 0`` ⇒ ``f`` monotone ⇒ a crossing iff the sign of
   ``g`` changes over the step, then polished by safeguarded Newton;
3. *one extremum*: ``|f''| - M3 h > 0`` ⇒ ``f'`` monotone ⇒ at most one extremum, located by
   safeguarded Newton on ``f'``, which splits the step into two monotone pieces (this is what
   finds a graze that dips into a wall by 1e-15 rad);
4. *tangential start*: ``f' = f'' = 0`` and ``|f'''| - M4 h > 0`` (leaving a wall at zero
   velocity and zero acceleration, as after a contact ends).

Here ``f`` is the function and each constraint is ``g_j = σ_j (f - c_j) >= 0``.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

#: Relative time resolution of a polished root.
TIME_TOLERANCE = 4e-16


def _clear_step(g: float, dg: float, m2: float) -> float:
    """Largest h with ``g + dg h - m2 h²/2 > 0`` (g >= 0)."""
    if m2 <= 0.0:
        return math.inf if dg >= 0.0 else (g / -dg if g > 0 else 0.0)
    disc = dg * dg + 2.0 * m2 * g
    return (dg + math.sqrt(disc)) / m2 if disc > 0 else 0.0


def _monotone_step(d1: float, d2: float, m3: float) -> float:
    """Largest h with ``|d1| - |d2| h - m3 h²/2 > 0``."""
    a1, a2 = abs(d1), abs(d2)
    if a1 == 0.0:
        return 0.0
    if m3 <= 0.0:
        return a1 / a2 if a2 > 0 else math.inf
    return (-a2 + math.sqrt(a2 * a2 + 2.0 * m3 * a1)) / m3


def polish(fn: Callable[[float], tuple[float, float]], a: float, b: float, fa: float,
           fb: float, guess: float | None = None) -> float:
    """A root of ``fn`` in ``[a, b]`` where ``fn`` is monotone and ``fa``, ``fb`` differ in sign
    (or ``fb == 0``).  ``fn(t) -> (value, derivative)``; Newton from ``guess``, kept inside the
    bracket (bisection otherwise).

    Returns a time at which the sign has already flipped (the side of ``b``), within a few
    rounding units of the root, so a crossing is never reported before it happens.
    """
    if fb == 0.0:
        return b
    if guess is None or not a < guess < b:
        guess = a + (b - a) * fa / (fa - fb)  # regula falsi
        if not a < guess < b:
            guess = 0.5 * (a + b)
    t = guess
    positive = fa > 0
    for _ in range(100):
        value, slope = fn(t)
        if value == 0.0:
            return t
        if (value > 0) == positive:
            a, fa = t, value
        else:
            b, fb = t, value
        tol = TIME_TOLERANCE * max(1.0, abs(t))
        if b - a <= 2.0 * tol:
            return b
        step = value / slope if slope != 0.0 else math.inf
        if abs(step) <= tol:
            if (value > 0) != positive:
                return t  # already past the root, within rounding of it
            # Converged from the near side: step just past the root to close the bracket.
            candidate = t - 2.0 * step
            if candidate == t:
                candidate = math.nextafter(t, b)
            if not a < candidate < b:
                return b  # b is within two Newton steps of the root
        else:
            candidate = t - step
            if not (a < candidate < b):
                candidate = 0.5 * (a + b)
        t = candidate
    return b


Evaluate = Callable[[float], Sequence[float]]
Bounds = Callable[[float, float, Sequence[float]], tuple[float, float, float]]


def first_crossing(evaluate: Evaluate, bounds: Bounds, constraints: Sequence[tuple[float, float]],
                   t_start: float, t_stop: float, max_step: float, *,
                   tangential_start: bool = False) -> tuple[float, int] | None:
    """First ``t`` in ``(t_start, t_stop]`` at which some ``σ_j (f(t) - c_j)`` reaches zero.

    ``evaluate(t)`` gives ``(f, f', f'', f''', ...)``; ``bounds(t, h, values)`` gives upper
    bounds of ``(|f''|, |f'''|, |f''''|)`` over ``[t, t + h]`` (``values = evaluate(t)``).
    ``tangential_start``: ``f`` leaves a constraint at ``t_start`` with ``f' = f'' = 0`` up to
    rounding (the end of a contact); the first step is then certified by the sign of ``f'''``.
    ``constraints`` are ``(σ_j, c_j)`` pairs with ``σ_j (f(t_start) - c_j) >= 0``.
    Returns ``(t, j)`` or ``None``.
    """
    t = t_start
    vals = evaluate(t)
    min_step = 1e-13 * max(1.0, abs(t_stop)) + 1e-15
    walls = [(float(sigma), float(c)) for sigma, c in constraints]

    def dfun(x: float) -> tuple[float, float]:
        v = evaluate(x)
        return v[1], v[2]

    def crossing_in_monotone(a: float, b: float, va: Sequence[float], vb: Sequence[float]
                             ) -> tuple[float, int] | None:
        # f monotone on [a, b]: the constraint it moves towards is the only candidate.
        best = None
        for j, (sigma, c) in enumerate(walls):
            ga = sigma * (va[0] - c)
            gb = sigma * (vb[0] - c)
            if gb <= 0.0 and ga > 0.0:
                def fn(x: float, sigma=sigma, c=c) -> tuple[float, float]:
                    v = evaluate(x)
                    return sigma * (v[0] - c), sigma * v[1]
                root = polish(fn, a, b, ga, gb, _taylor_guess(va, c, a, b, ga, gb))
                if best is None or root < best[0]:
                    best = (root, j)
            elif gb < 0.0 and ga <= 0.0 and sigma * va[1] <= 0.0:
                # Starting on the constraint (or at rounding distance) and moving into it.
                best = (a, j) if best is None or a < best[0] else best
        return best

    while t < t_stop:
        h = t_stop - t
        if h > max_step:
            h = max_step
        m2, m3, m4 = bounds(t, h, vals)
        f0, f1, f2 = vals[0], vals[1], vals[2]
        clear = math.inf
        for sigma, c in walls:
            step = _clear_step(sigma * (f0 - c), sigma * f1, m2)
            if step < clear:
                clear = step
        if clear >= h:
            t += h
            vals = evaluate(t)
            continue
        mono = min(h, _monotone_step(f1, f2, m3))
        extremum = min(h, abs(f2) / m3 if m3 > 0 else (h if f2 != 0 else 0.0))
        tangent = 0.0
        f3 = vals[3]
        if (tangential_start and t == t_start and f3 != 0.0 and f1 * f3 >= 0.0
                and f2 * f3 >= -1e-12 * f3 * f3 * h):
            # f' and f'' start at zero (up to rounding) or already move the way the third
            # derivative does, and it keeps its sign: f is monotone over the step.
            tangent = min(h, 0.5 * abs(f3) / m4 if m4 > 0 else h)
        best = max(clear, mono, extremum, tangent)
        if best < min_step:
            # Degenerate: f' = f'' = 0 at a point on a wall.  Step over it, checking the end.
            b = min(t + min_step, t_stop)
            vb = evaluate(b)
            hit = crossing_in_monotone(t, b, vals, vb)
            if hit:
                return hit
            t, vals = b, vb
            continue
        b = t + best
        if b > t_stop:
            b = t_stop
        vb = evaluate(b)
        if best == clear:
            t, vals = b, vb
            continue
        if best == mono or best == tangent:
            hit = crossing_in_monotone(t, b, vals, vb)
            if hit:
                return hit
            t, vals = b, vb
            continue
        # f' monotone on [t, b]: split at the extremum, if any.
        if (f1 > 0) != (vb[1] > 0) and f1 != 0.0 and vb[1] != 0.0:
            tm = polish(dfun, t, b, f1, vb[1])
            vm = evaluate(tm)
            hit = crossing_in_monotone(t, tm, vals, vm) or crossing_in_monotone(tm, b, vm, vb)
        else:
            hit = crossing_in_monotone(t, b, vals, vb)
        if hit:
            return hit
        t, vals = b, vb
    return None


def _taylor_guess(va: Sequence[float], c: float, a: float, b: float, ga: float, gb: float
                  ) -> float:
    """A root estimate of ``f = c`` in ``[a, b]`` from the cubic Taylor polynomial at ``a``
    (a few Newton steps on the polynomial; regula falsi if that leaves the bracket)."""
    guess = a + (b - a) * ga / (ga - gb)
    d0, d1, d2, d3 = va[0] - c, va[1], 0.5 * va[2], va[3] / 6.0
    tau = guess - a
    for _ in range(4):
        value = ((d3 * tau + d2) * tau + d1) * tau + d0
        slope = (3.0 * d3 * tau + 2.0 * d2) * tau + d1
        if slope == 0.0:
            break
        tau -= value / slope
    x = a + tau
    return x if a < x < b else guess
