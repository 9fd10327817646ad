"""The gas-law manoeuvre solver compiled with numba: the same integration as the ``solve_ivp`` reference.

:func:`integrate` runs the whole manoeuvre of :func:`model.transient.simulate_nonlinear` in compiled code. It
follows the reference step for step: scipy's DOP853 (its coefficients, error norm, step-size control, initial
step selection and 7th-order dense output), a new integration at each change between input running and input
constant (the same maximum steps) and at each located lift-off or touchdown (the same short first step), events
found by a sign change of the tyre spring ``F_0 + k_t (z_g - z_u)`` between the ends of an accepted step and
located on the dense output by Brent's method with scipy's tolerances. The right-hand side is the reference's:
the accumulators' ride gas law, unilateral tyres (optionally damped), inputs interpolated linearly between
samples. Outputs are the samples, the accelerations at the samples and the located flights; everything after
(tyre loads, flights seen only in the samples, metrics) is the reference's own code.

A trial stage past an accumulator's bottomed-out diaphragm (the gas law's NaN), contact chatter or a step that
becomes too small stop the compiled integration with a status (:data:`FAILED`); the caller then runs the
reference, which either recovers the same way scipy does or raises the reference's error.

numba compiles these functions on first use and caches the machine code next to this file (``cache=True``):
the first run in a fresh environment pays the compilation, later processes load it.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _dop

__all__ = ["CHATTER", "FAILED", "OK", "TABLEAU", "integrate", "modal_outputs"]

OK, FAILED, CHATTER = 0, 1, 2
"""Status of :func:`integrate`: finished; stopped (NaN gas law or too small a step); too many contact events."""

_N = _dop.N_STAGES
TABLEAU = (
    np.ascontiguousarray(_dop.A[:_N, :_N]),
    np.ascontiguousarray(_dop.B),
    np.ascontiguousarray(_dop.C[:_N]),
    np.ascontiguousarray(_dop.E3),
    np.ascontiguousarray(_dop.E5),
    np.ascontiguousarray(_dop.D),
    np.ascontiguousarray(_dop.A[_N + 1 :]),
    np.ascontiguousarray(_dop.C[_N + 1 :]),
)
"""scipy's DOP853 coefficients: A, B, C, E3, E5, D, A_EXTRA, C_EXTRA."""

_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0  # scipy's Runge-Kutta step control
_EPS = np.finfo(float).eps


@njit(cache=True)
def _rhs(time, y, out, p):
    """State derivative of the reference's :meth:`_NonlinearForces.rhs`; returns False if the gas law is NaN."""
    (t, h, ext, road, k_base, damping, m_inv, g, p_bar, v_bar, held, index, f0, k_t, c_t, unilateral) = p
    n = t.size
    i = min(int(time / h), n - 2)
    s = (time - t[i]) / h
    f = out[:7]  # the generalised force first, in the half of ``out`` that the velocities fill last
    for j in range(7):
        acc = (1.0 - s) * ext[i, j] + s * ext[i + 1, j]
        for k in range(7):
            acc -= k_base[j, k] * y[k] + damping[j, k] * y[7 + k]
        f[j] = acc
    finite = True
    for c in range(g.shape[0]):
        drawn = 0.0
        for k in range(7):
            drawn += g[c, k] * y[k]
        gas = v_bar + drawn
        if drawn > held:
            pressure = np.nan
            finite = False
        elif gas > 0.0:
            pressure = p_bar * (v_bar / gas) ** index
        else:
            pressure = np.inf
        for k in range(7):
            f[k] += g[c, k] * (pressure - p_bar)
    for w in range(4):
        spring = f0[w] + k_t[w] * ((1.0 - s) * road[i, w] + s * road[i + 1, w] - y[3 + w])
        if c_t > 0.0:
            load = spring + c_t * ((road[i + 1, w] - road[i, w]) / h - y[10 + w])
            if unilateral:
                load = max(load, 0.0) if spring > 0.0 else 0.0
            f[3 + w] += load - spring
        elif unilateral:
            f[3 + w] -= min(spring, 0.0)
    for j in range(7):
        acc = 0.0
        for k in range(7):
            acc += m_inv[j, k] * f[k]
        out[7 + j] = acc
    for j in range(7):
        out[j] = y[7 + j]
    return finite


@njit(cache=True)
def _tyre(time, y, w, p):
    """Tyre spring ``F_0 + k_t (z_g - z_u)`` of wheel ``w`` (the event function), N."""
    t, h, road, f0, k_t = p[0], p[1], p[3], p[12], p[13]
    i = min(int(time / h), t.size - 2)
    s = (time - t[i]) / h
    return f0[w] + k_t[w] * ((1.0 - s) * road[i, w] + s * road[i + 1, w] - y[3 + w])


@njit(cache=True)
def _norm(x):
    return np.sqrt(np.sum(x * x) / x.size)


@njit(cache=True)
def _initial_step(t0, y0, f0, t_bound, max_step, rtol, atol, p):
    """scipy's ``select_initial_step`` (error estimator order 7)."""
    interval = abs(t_bound - t0)
    if interval == 0.0:
        return 0.0
    scale = atol + np.abs(y0) * rtol
    d0 = _norm(y0 / scale)
    d1 = _norm(f0 / scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval)
    f1 = np.empty(y0.size)
    _rhs(t0 + h0, y0 + h0 * f0, f1, p)
    d2 = _norm((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, interval, max_step)


@njit(cache=True)
def _dense(time, t_old, step, y_old, dense, out):
    """scipy's DOP853 dense output at ``time`` within the step ``[t_old, t_old + step]``."""
    x = (time - t_old) / step
    out[:] = 0.0
    m = dense.shape[0]
    for i in range(m):
        out += dense[m - 1 - i]
        if i % 2 == 0:
            out *= x
        else:
            out *= 1.0 - x
    out += y_old


@njit(cache=True)
def _event_value(time, w, t_old, step, y_old, dense, p, work):
    _dense(time, t_old, step, y_old, dense, work)
    return _tyre(time, work, w, p)


@njit(cache=True)
def _brentq(w, xa, xb, t_old, step, y_old, dense, p, work):
    """scipy's ``brentq`` (xtol = rtol = 4 eps, 100 iterations) on the event of wheel ``w`` over the dense
    output."""
    xtol = rtol = 4.0 * _EPS
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre = _event_value(xpre, w, t_old, step, y_old, dense, p, work)
    fcur = _event_value(xcur, w, t_old, step, y_old, dense, p, work)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (np.signbit(fpre) != np.signbit(fcur)):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre, scur = sbis, sbis
        else:
            spre, scur = sbis, sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = _event_value(xcur, w, t_old, step, y_old, dense, p, work)
    return xcur


@njit(cache=True)
def _solve(t0, y0, stop, max_step, first_step, airborne, events, filled, states, rtol, atol, tab, p, result):
    """One ``solve_ivp`` call of the reference: DOP853 from ``t0`` to ``stop`` with the four contact events
    (terminal; none without ``events``) and the samples ``t[filled:]`` up to ``stop``. Returns (status,
    samples filled, event wheel); status 0 finished, 1 an event (its time in ``result[0]``, its state in
    ``result[1:]``), -1 failed."""
    a_mat, b_vec, c_vec, e3, e5, d_mat, a_extra, c_extra = tab
    t = p[0]
    n = y0.size
    n_stages = b_vec.size
    k_ext = np.zeros((d_mat.shape[1], n))
    dense = np.empty((7, n))
    work = np.empty(n)
    y = y0.copy()
    f = np.empty(n)
    if not _rhs(t0, y, f, p):
        return -1, filled, -1
    if first_step > 0.0:
        h_abs = min(first_step, stop - t0)
    else:
        h_abs = _initial_step(t0, y, f, stop, max_step, rtol, atol, p)
    g_old = np.empty(4)
    g_new = np.empty(4)
    for w in range(4):
        g_old[w] = _tyre(t0, y, w, p)
    tt = t0
    y_new = np.empty(n)
    f_new = np.empty(n)
    y_stage = np.empty(n)
    y_old = np.empty(n)
    while True:
        min_step = 10.0 * abs(np.nextafter(tt, np.inf) - tt)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                return -1, filled, -1
            t_new = tt + h_abs
            if t_new - stop > 0.0:
                t_new = stop
            step = t_new - tt
            h_abs = abs(step)
            k_ext[0] = f
            ok = True
            for s in range(1, n_stages):
                for q in range(n):
                    acc = 0.0
                    for r in range(s):
                        acc += k_ext[r, q] * a_mat[s, r]
                    y_stage[q] = y[q] + acc * step
                ok &= _rhs(tt + c_vec[s] * step, y_stage, k_ext[s], p)
            for q in range(n):
                acc = 0.0
                for r in range(n_stages):
                    acc += k_ext[r, q] * b_vec[r]
                y_new[q] = y[q] + step * acc
            ok &= _rhs(t_new, y_new, f_new, p)
            if not ok:
                return -1, filled, -1  # the gas law's NaN: the reference decides what follows
            k_ext[n_stages] = f_new
            e5n = e3n = 0.0
            for q in range(n):
                scale = atol + max(abs(y[q]), abs(y_new[q])) * rtol
                err5 = err3 = 0.0
                for r in range(n_stages + 1):
                    err5 += k_ext[r, q] * e5[r]
                    err3 += k_ext[r, q] * e3[r]
                e5n += (err5 / scale) ** 2
                e3n += (err3 / scale) ** 2
            if e5n == 0.0 and e3n == 0.0:
                error = 0.0
            else:
                error = h_abs * e5n / np.sqrt((e5n + 0.01 * e3n) * n)
            if error < 1.0:
                factor = _MAX_FACTOR if error == 0.0 else min(_MAX_FACTOR, _SAFETY * error ** (-1.0 / 8.0))
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * error ** (-1.0 / 8.0))
            rejected = True
        t_old = tt
        y_old[:] = y
        tt = t_new
        y[:] = y_new
        f[:] = f_new
        finished = tt - stop >= 0.0
        have_dense = False
        # events: a sign change of the tyre spring in the direction that flips the wheel's state
        first_root, wheel = np.inf, -1
        for w in range(4):
            g_new[w] = _tyre(tt, y, w, p)
            up = g_old[w] <= 0.0 and g_new[w] >= 0.0
            down = g_old[w] >= 0.0 and g_new[w] <= 0.0
            if events and ((up and airborne[w]) or (down and not airborne[w])):
                if not have_dense:
                    _dense_coefficients(t_old, step, y_old, y, f, k_ext, dense, a_extra, c_extra, d_mat, p)
                    have_dense = True
                root = _brentq(w, t_old, tt, t_old, step, y_old, dense, p, work)
                if root < first_root:
                    first_root, wheel = root, w
        until = first_root if wheel >= 0 else tt
        while filled < t.size and t[filled] <= until:
            if not have_dense:
                _dense_coefficients(t_old, step, y_old, y, f, k_ext, dense, a_extra, c_extra, d_mat, p)
                have_dense = True
            _dense(t[filled], t_old, step, y_old, dense, states[filled])
            filled += 1
        if wheel >= 0:
            result[0] = first_root
            _dense(first_root, t_old, step, y_old, dense, work)
            result[1:] = work
            return 1, filled, wheel
        g_old[:] = g_new
        if finished:
            return 0, filled, -1


@njit(cache=True)
def _dense_coefficients(t_old, step, y_old, y, f, k_ext, dense, a_extra, c_extra, d_mat, p):
    """scipy's ``Dop853DenseOutput`` coefficients of the last step (three extra stages)."""
    n = y.size
    n_stages = 12
    dy = np.empty(n)
    for e in range(a_extra.shape[0]):
        s = n_stages + 1 + e
        dy[:] = 0.0
        for r in range(s):
            dy += a_extra[e, r] * k_ext[r]
        _rhs(t_old + c_extra[e] * step, y_old + dy * step, k_ext[s], p)
    delta = y - y_old
    dense[0] = delta
    dense[1] = step * k_ext[0] - delta
    dense[2] = 2.0 * delta - step * (f + k_ext[0])
    for r in range(d_mat.shape[0]):
        acc = np.zeros(n)
        for c in range(d_mat.shape[1]):
            acc += d_mat[r, c] * k_ext[c]
        dense[3 + r] = step * acc


@njit(cache=True)
def _flip(w, time, airborne, lifted_at, flights, count):
    if airborne[w]:
        flights[count, 0] = w
        flights[count, 1] = lifted_at[w]
        flights[count, 2] = time
        count += 1
    else:
        lifted_at[w] = time
    airborne[w] = not airborne[w]
    return count


@njit(cache=True)
def _integrate(seg_end, seg_active, rtol, atol, max_events, unilateral, tab, p, states, accel, flights):
    t, h, f0, k_t = p[0], p[1], p[12], p[13]
    n = t.size
    airborne = np.zeros(4, dtype=np.bool_)
    lifted_at = np.full(4, np.nan)
    # np.int64, not the literal 0: numba would compile _solve and _flip once more for a literal argument
    count = np.int64(0)
    t0 = t[0]
    y0 = np.zeros(14)
    filled = np.int64(0)
    first_step = -1.0
    events_seen = 0
    result = np.empty(15)
    while t0 < t[n - 1]:
        j = 0
        while t[seg_end[j]] <= t0:
            j += 1
        last = seg_end[j]
        stop = t[last]
        max_step = max(h, 1e-3) * 5.0 if seg_active[j] else np.inf
        status, filled, wheel = _solve(
            t0, y0, stop, max_step, first_step, airborne, unilateral, filled, states, rtol, atol, tab, p, result
        )
        if status < 0:
            return FAILED, count
        if status == 0:
            t0, y0, first_step = stop, states[last].copy(), -1.0
            # a flight shorter than one step has no event (the force law holds anyway): resynchronise
            for w in range(4):
                if (_tyre(t0, y0, w, p) < 0.0) != airborne[w]:
                    count = _flip(w, t0, airborne, lifted_at, flights, count)
            continue
        events_seen += 1
        if events_seen > max_events:
            return CHATTER, count
        t0 = result[0]
        y0 = result[1:].copy()
        i = min(int(t0 / h), n - 2)
        for w in range(4):
            load = _tyre(t0, y0, w, p)
            rate = k_t[w] * ((p[3][i + 1, w] - p[3][i, w]) / h - y0[10 + w])
            at_zero = abs(load) <= 1e-9 * f0[w]
            if w == wheel or (at_zero and (rate > 0.0 if airborne[w] else rate < 0.0)):
                count = _flip(w, t0, airborne, lifted_at, flights, count)
        first_step = h / 50.0
    if filled != n:
        return FAILED, count
    for w in range(4):
        if airborne[w]:
            flights[count, 0] = w
            flights[count, 1] = lifted_at[w]
            flights[count, 2] = np.nan
            count += 1
    for k in range(n):
        _rhs(t[k], states[k], accel[k], p)
    return OK, count


def integrate(
    forces,
    segments: list[tuple[int, bool]],
    *,
    rtol: float,
    atol: float,
    unilateral: bool,
    max_events: int,
) -> tuple[int, np.ndarray, np.ndarray, list[tuple[int, float, float]]]:
    """Integrate the manoeuvre of ``forces`` (a :class:`model.transient._NonlinearForces`) in compiled code.

    Parameters
    ----------
    forces : the reference's force model (its arrays are read, nothing is called)
    segments : ``(end sample, input changing)`` runs, as the reference integrates them
    rtol, atol : DOP853 tolerances
    unilateral : tyres that cannot pull (False: bilateral)
    max_events : lift-off and touchdown events beyond which the contact chatters

    Returns
    -------
    status : :data:`OK`, :data:`FAILED` or :data:`CHATTER`
    states : shape (n, 14); displacements and velocities at the samples
    accelerations : shape (n, 7); at the samples
    flights : list of (wheel, lift, touchdown), s; located by events (touchdown NaN if still airborne)
    """
    model = forces.model
    acc = model.prihps.accumulator if model.prihps is not None else None
    g = np.ascontiguousarray(forces.g, dtype=float).reshape(-1, 7)
    p = (
        np.ascontiguousarray(forces.t, dtype=float),
        float(forces.h),
        np.ascontiguousarray(forces.u_ext, dtype=float),
        np.ascontiguousarray(forces.inputs.road, dtype=float),
        np.ascontiguousarray(forces.k_base, dtype=float),
        np.ascontiguousarray(model.damping, dtype=float),
        np.ascontiguousarray(forces.m_inv, dtype=float),
        g,
        float(acc.mean_pressure) if acc is not None else 0.0,
        float(acc.mean_gas_volume) if acc is not None else 1.0,
        float(acc.precharge_volume - acc.mean_gas_volume) if acc is not None else np.inf,
        float(forces.index),
        np.ascontiguousarray(forces.f0, dtype=float),
        np.ascontiguousarray(np.broadcast_to(forces.k_t, (4,)), dtype=float),
        float(forces.c_t),
        bool(unilateral),
    )
    n = forces.t.size
    states = np.zeros((n, 14))
    accel = np.zeros((n, 14))
    flights = np.zeros((max_events + 4 * len(segments) + 8, 3))  # an event or a resynchronisation each
    seg_end = np.array([j for j, _ in segments], dtype=np.int64)
    seg_active = np.array([a for _, a in segments], dtype=np.bool_)
    status, count = _integrate(
        seg_end,
        seg_active,
        float(rtol),
        float(atol),
        int(max_events),
        bool(unilateral),
        TABLEAU,
        p,
        states,
        accel,
        flights,
    )
    found = [(int(w), float(lift), float(touch)) for w, lift, touch in flights[:count]]
    if status == OK and not (np.all(np.isfinite(states)) and np.all(np.isfinite(accel))):
        status = FAILED  # an accumulator's gas compressed to nothing (the gas law's inf)
    return int(status), states, accel[:, 7:], found


@njit(cache=True)
def modal_outputs(e, beta0, beta1, modal_input, output, count, u):
    """Outputs of a stack of linear systems from rest, by the first-order-hold recursion of its modes
    (:func:`model.transient.modal_step_response`).

    Mode ``j`` of design ``d`` obeys ``q_0 = 0``, ``q_i = e q_{i-1} + beta1 w_i + beta0 w_{i-1}`` with
    ``w_i = modal_input[d, j] . u_i``; the outputs are ``y_i = Re(sum_j output[d, :, j] q_j)``.

    Parameters
    ----------
    e, beta0, beta1 : numpy.ndarray, complex, shape (n, m); ``e^{lambda h}`` and the hold's input weights
    modal_input : numpy.ndarray, complex, shape (n, m, p); the inputs' projection on the modes
    output : numpy.ndarray, complex, shape (n, r, m); each output's modal coefficients
    count : numpy.ndarray of int, shape (n,); the design's modes are its first ``count`` (the others unused)
    u : numpy.ndarray, shape (k, p); the input samples (shared by the stack)

    Returns
    -------
    numpy.ndarray, shape (n, r, k)
    """
    n = e.shape[0]
    k, p = u.shape
    r = output.shape[1]
    y = np.zeros((n, r, k))
    for d in range(n):
        for j in range(count[d]):
            ej, b0, b1 = e[d, j], beta0[d, j], beta1[d, j]
            w_prev = 0.0j
            for c in range(p):
                w_prev += modal_input[d, j, c] * u[0, c]
            q = 0.0j
            for i in range(1, k):
                w = 0.0j
                for c in range(p):
                    w += modal_input[d, j, c] * u[i, c]
                q = ej * q + b1 * w + b0 * w_prev
                w_prev = w
                for o in range(r):
                    y[d, o, i] += output[d, o, j].real * q.real - output[d, o, j].imag * q.imag
    return y
