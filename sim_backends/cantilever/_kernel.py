"""The exact stepping kernel, compiled with numba (exact.pure_kernel() loads the same source
again without numba: the interpreted, pure-numpy path the tests compare against).

Per contact state the system is linear and time-invariant with B = alpha C, so in the modes
of (C, A) each coordinate obeys  xi'' + alpha w^2 xi' + w^2 xi = g0 + g1 tau  over a step on
which delta(t) and the air-force ramp are linear in time. Its solution is closed form:

    xi = a + b tau + e(tau),   b = g1 / w^2,   a = (g0 - alpha g1) / w^2,
    [e, e'](tau) = exp(M tau) [e, e'](0),   M = [[0, 1], [-w^2, -alpha w^2]],

with exp(M tau) evaluated per 2x2 block from its roots in forms that neither overflow nor
cancel (damping ratios run from 0 to ~2e4 here; the fast roots reach -1e12 1/s): the root
pair for strongly overdamped modes, sin/cos for underdamped ones, the power series of
cosh(d tau) and sinh(d tau)/d near critical damping. No 8x8 matrix exponential is formed.

Contact switches are located inside a step by a bracketing root finder on the contact
indicator (Newton steps inside an Illinois bracket, see _find_root), to
`EVENT_TIME_TOLERANCE` of the step, and the step is resumed in the other state from the
switch. A switch that would open and close inside one step (a brief touch, a brief release)
is caught by looking for an interior extremum of the indicator when its derivative changes
sign across the step.

Speed (docs/model.md, Performance): a step without a switch costs two closed-form
propagations and the kinematics at both ends; the interior-extremum tests run out of line
only when the cheap end tests (_may_switch_inside) cannot rule a switch out (calling the
large function on every step cost ~3x the step itself). A root search takes ~3 evaluations
when the root lies in the smooth part of the step and ~10 when it lies in the ns transient
of the fast modes after a switch or a kink (Illinois alone: 12-30).

The air force F1(eta1) is the only nonlinearity. Over each step it is taken as the straight
line between F1 at the step start and F1 at the step end, the end value from a predictor step
and one corrector step (trapezoidal in the force, second order). Its error is bounded in
docs/model.md; for the Table 1 levers at <= 60 Pa it is below 1e-15 m.

Conventions of the arrays: state index s = 0 free, 1 in contact. w2[s, j], phi[s, i, j]
(q = phi xi), tomod[s, j, i] (xi = tomod q). Times are relative to the call's start.
"""

from __future__ import annotations

import math

import numpy as np

if globals().get("_FORCE_PURE", False):  # set by exact.pure_kernel(): the interpreted copy

    def njit(*args, **kwargs):
        return lambda func: func

else:
    from numba import njit

    from sim_backends.cantilever import kernel_cache

    kernel_cache.configure()  # before the decorators below: they read numba's cache folder


EVENT_TIME_TOLERANCE = 1e-12  # relative to the step length
MAX_EVENTS_PER_STEP = 64
_SERIES_TERMS = 12


@njit(cache=True)
def mode_coefficients(w2, alpha, tau, out):
    """exp(M tau) of one damped mode: out = (c00, c01, c10, c11)."""
    beta = alpha * w2
    mu = -0.5 * beta
    d2 = mu * mu - w2
    x = d2 * tau * tau
    if abs(x) < 1.0:
        # near critical damping: Ch = sum x^n/(2n)!, S = tau sum x^n/(2n+1)!
        ch = 1.0
        s = 1.0
        term_c = 1.0
        term_s = 1.0
        for n in range(1, _SERIES_TERMS):
            term_c = term_c * x / ((2 * n - 1) * (2 * n))
            term_s = term_s * x / ((2 * n) * (2 * n + 1))
            ch += term_c
            s += term_s
        s *= tau
        em = math.exp(mu * tau)
        out[0] = em * (ch - mu * s)
        out[1] = em * s
        out[2] = -w2 * em * s
        out[3] = em * (ch + mu * s)
    elif x < 0.0:
        nu = math.sqrt(-d2)
        em = math.exp(mu * tau)
        s = math.sin(nu * tau) / nu
        ch = math.cos(nu * tau)
        out[0] = em * (ch - mu * s)
        out[1] = em * s
        out[2] = -w2 * em * s
        out[3] = em * (ch + mu * s)
    else:
        # overdamped: fast root from the sum, slow root from the product (no cancellation)
        d = math.sqrt(d2)
        s_fast = mu - d
        s_slow = w2 / s_fast
        e_slow = math.exp(s_slow * tau)
        e_fast = math.exp(s_fast * tau)
        gap = s_slow - s_fast
        dd = (e_slow - e_fast) / gap
        out[0] = (s_slow * e_fast - s_fast * e_slow) / gap
        out[1] = dd
        out[2] = -w2 * dd
        out[3] = (s_slow * e_slow - s_fast * e_fast) / gap


@njit(cache=True)
def _air_force(air, eta1):
    return ((air[0] * eta1 + air[1]) * eta1 + air[2]) * eta1 + air[3]


@njit(cache=True)
def _forcing(s, phi, k0, alpha, f2, d0, d1, f1a, f1s, g0, g1):
    """Modal forcing g = phi^T Q as g0 + g1 tau (Q of eq. A14, h = alpha k)."""
    k = k0 if s == 1 else 0.0
    q1_0 = -f1a
    q1_1 = -f1s
    q3_0 = -f2 + k * (d0 + alpha * d1)
    q3_1 = k * d1
    for j in range(4):
        g0[j] = phi[s, 0, j] * q1_0 + phi[s, 2, j] * q3_0
        g1[j] = phi[s, 0, j] * q1_1 + phi[s, 2, j] * q3_1


@njit(cache=True)
def _propagate(w2s, alpha, coef, g0, g1, tau, xi, xid, xi_out, xid_out):
    """Closed-form modal step of length tau with forcing g0 + g1 t (coef = exp(M tau))."""
    for j in range(4):
        b = g1[j] / w2s[j]
        a = (g0[j] - alpha * g1[j]) / w2s[j]
        e = xi[j] - a
        ed = xid[j] - b
        xi_out[j] = a + b * tau + (coef[j, 0] * e + coef[j, 1] * ed)
        xid_out[j] = b + (coef[j, 2] * e + coef[j, 3] * ed)


@njit(cache=True)
def _tip_kinematics(s, phi, w2s, alpha, g0, g1, tau, xi, xid, d0, d1, out3):
    """Penetration p = delta - eta2 and its first two derivatives at local time tau."""
    eta = 0.0
    etad = 0.0
    etadd = 0.0
    for j in range(4):
        acc = g0[j] + g1[j] * tau - alpha * w2s[j] * xid[j] - w2s[j] * xi[j]
        eta += phi[s, 2, j] * xi[j]
        etad += phi[s, 2, j] * xid[j]
        etadd += phi[s, 2, j] * acc
    out3[0] = d0 + d1 * tau - eta
    out3[1] = d1 - etad
    out3[2] = -etadd


@njit(cache=True)
def _indicator(kind, alpha, pk):
    """kind 0: contact force / k0 = p + alpha p'; kind 1: min(p, p + alpha p') (free state);
    kind 2: p'; kind 3: d/dt (p + alpha p'); kind 4: p."""
    if kind == 4:
        return pk[0]
    if kind == 0:
        return pk[0] + alpha * pk[1]
    if kind == 1:
        c = pk[0] + alpha * pk[1]
        return pk[0] if pk[0] < c else c
    if kind == 2:
        return pk[1]
    return pk[1] + alpha * pk[2]


@njit(cache=True)
def _eval_indicator(kind, s, phi, w2s, alpha, g0, g1, tau, xi, xid, d0, d1, work):
    """The indicator at tau; leaves p, p', p'', p''' there in work[3] (for the slope)."""
    coef, xi_t, xid_t, pk, _ = work
    for j in range(4):
        mode_coefficients(w2s[j], alpha, tau, coef[j])
    _propagate(w2s, alpha, coef, g0, g1, tau, xi, xid, xi_t, xid_t)
    eta = 0.0
    etad = 0.0
    etadd = 0.0
    etaddd = 0.0
    for j in range(4):
        acc = g0[j] + g1[j] * tau - alpha * w2s[j] * xid_t[j] - w2s[j] * xi_t[j]
        jerk = g1[j] - alpha * w2s[j] * acc - w2s[j] * xid_t[j]
        eta += phi[s, 2, j] * xi_t[j]
        etad += phi[s, 2, j] * xid_t[j]
        etadd += phi[s, 2, j] * acc
        etaddd += phi[s, 2, j] * jerk
    pk[0] = d0 + d1 * tau - eta
    pk[1] = d1 - etad
    pk[2] = -etadd
    pk[3] = -etaddd
    return _indicator(kind, alpha, pk)


@njit(cache=True)
def _slope(kind, alpha, pk):
    """d/dt of _indicator(kind) from p, p', p'', p''' (kind 1: of the smaller of p and c)."""
    if kind == 4:
        return pk[1]
    if kind == 0:
        return pk[1] + alpha * pk[2]
    if kind == 1:
        return pk[1] if pk[0] < pk[0] + alpha * pk[1] else pk[1] + alpha * pk[2]
    if kind == 2:
        return pk[2]
    return pk[2] + alpha * pk[3]


@njit(cache=True)
def _is_switched(kind, value):
    # contact (0) ends when the force is no longer compressive; free (1) ends when both
    # penetration and force are positive; for derivative roots (2, 3) "switched" = negative.
    if kind == 1:
        return value > 0.0
    return value <= 0.0


@njit(cache=True)
def _newton_trial(x, f_x, df_x, lo, hi, tol):
    """Newton step from x, aimed a quarter tolerance beyond the root it predicts (so that a
    converged step also closes the bracket); -1 if it leaves (lo, hi) or has no slope."""
    if not df_x != 0.0:  # zero or NaN
        return -1.0
    step = -f_x / df_x
    m = x + step + (0.25 * tol if step > 0.0 else -0.25 * tol)
    if lo < m < hi:
        return m
    return -1.0


@njit(cache=True)
def _find_root(
    kind, flip, watch, s, phi, w2s, alpha, g0, g1, lo, hi, f_lo, f_hi, xi, xid, d0, d1, work
):
    """Bracketing root finder on [lo, hi] (f_lo unswitched, f_hi switched after the flip).

    Returns the end of the final bracket on the switched side, narrower than
    `EVENT_TIME_TOLERANCE` of the initial one. The bracket always keeps its sign change, as
    with plain Illinois; only the trial points differ, in this order of preference:
    1. Newton from the last point (the slope comes with each evaluation), if it stays in
       the bracket and its step is at most half the one before last;
    2. Newton from the other end of the bracket, if it stays in the bracket;
    3. the largest fast-mode settling time (`work[4]`, descending) in the first quarter of
       the bracket: after a switch or a kink a transient of a few ns can hold the root,
       which neither Newton from the smooth part nor the secant would approach quickly;
    4. the Illinois secant.

    With watch >= 0 (the root of a derivative, to test an extremum): the contact indicator
    of kind `watch` is tested at every trial point and the first switched one is returned,
    else -1 once converged (as testing the extremum itself: with one extremum in the
    bracket, the indicator crosses once between the unswitched start and any switched
    point, and the root search that follows finds that crossing).
    """
    tol = EVENT_TIME_TOLERANCE * (hi - lo)
    sign = -1.0 if flip else 1.0
    ladder = work[4][s]
    side = 0
    last_is_lo = False
    # true values and slopes at the bracket ends (f_lo, f_hi carry the Illinois weights)
    v_lo = f_lo
    v_hi = f_hi
    dv_lo = math.nan
    dv_hi = math.nan
    step_1 = math.inf
    step_2 = math.inf
    for it in range(200):
        if hi - lo <= tol:
            break
        if last_is_lo:
            x, v_x, dv_x, y, v_y, dv_y = lo, v_lo, dv_lo, hi, v_hi, dv_hi
        else:
            x, v_x, dv_x, y, v_y, dv_y = hi, v_hi, dv_hi, lo, v_lo, dv_lo
        m = _newton_trial(x, v_x, dv_x, lo, hi, tol)
        if m >= 0.0 and abs(m - x) > 0.5 * step_2:
            m = -1.0
        if m < 0.0:
            m = _newton_trial(y, v_y, dv_y, lo, hi, tol)
            if m >= 0.0:
                step_1 = math.inf  # a fresh Newton sequence from the other end
        if m < 0.0 and it > 0:
            for j in range(ladder.shape[0]):
                if lo < ladder[j] < lo + 0.25 * (hi - lo):
                    m = ladder[j]
                    break
        if m < 0.0:
            m = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            if not (lo < m < hi):
                m = 0.5 * (lo + hi)
        step_2 = step_1
        step_1 = abs(m - x)
        f_m = sign * _eval_indicator(kind, s, phi, w2s, alpha, g0, g1, m, xi, xid, d0, d1, work)
        if watch >= 0 and _is_switched(watch, _indicator(watch, alpha, work[3])):
            return m
        df_m = sign * _slope(kind, alpha, work[3])
        if _is_switched(kind, f_m):
            hi = m
            f_hi = f_m
            v_hi = f_m
            dv_hi = df_m
            last_is_lo = False
            if side == 1:
                f_lo *= 0.5
            side = 1
        else:
            lo = m
            f_lo = f_m
            v_lo = f_m
            dv_lo = df_m
            last_is_lo = True
            if side == -1:
                f_hi *= 0.5
            side = -1
    return -1.0 if watch >= 0 else hi


@njit(cache=True)
def _settling_ladder(w2s, alpha, h, out):
    """Times (descending, 0 = unused) by which the fast root of each strongly overdamped mode
    has decayed by e^-40, for those that settle within a hundredth of the step h."""
    n = 0
    for j in range(4):
        mu = -0.5 * alpha * w2s[j]
        d2 = mu * mu - w2s[j]
        if d2 > 0.0:
            t = 40.0 / (math.sqrt(d2) - mu)
            if t < 0.01 * h:
                out[n] = t
                n += 1
    for i in range(n):  # sort descending (4 values)
        for k in range(i + 1, n):
            if out[k] > out[i]:
                out[i], out[k] = out[k], out[i]


@njit(cache=True)
def run_kernel(
    knot_t,
    knot_d,
    out_t,
    w2,
    phi,
    tomod,
    alpha,
    k0,
    f2,
    air,
    has_air,
    h_std,
    q,
    v,
    status,
    out_q,
    out_v,
    out_contact,
    ev_t,
    ev_kind,
):
    """March through knots and output times; returns the number of contact events.

    status[0]: contact state (0/1), in and out; status[1]: F1 slope (N/s) carried between
    calls as the predictor. q, v (physical) are updated in place to the state at out_t[-1].
    """
    n_out = out_t.shape[0]
    n_knots = knot_t.shape[0]
    cap = ev_t.shape[0]
    s = int(status[0])
    f1s = status[1]

    xi = np.empty(4)
    xid = np.empty(4)
    xi_e = np.empty(4)
    xid_e = np.empty(4)
    g0 = np.empty(4)
    g1 = np.empty(4)
    pk = np.empty(3)
    pk0 = np.empty(3)
    coef = np.empty((4, 4))
    coef_std = np.empty((2, 4, 4))
    ladder = np.zeros((2, 4))
    for state in range(2):
        _settling_ladder(w2[state], alpha, h_std, ladder[state])
    work = (np.empty((4, 4)), np.empty(4), np.empty(4), np.empty(4), ladder)

    for state in range(2):
        for j in range(4):
            mode_coefficients(w2[state, j], alpha, h_std, coef_std[state, j])
    for j in range(4):
        xi[j] = 0.0
        xid[j] = 0.0
        for i in range(4):
            xi[j] += tomod[s, j, i] * q[i]
            xid[j] += tomod[s, j, i] * v[i]

    t = 0.0
    k = 0
    i_out = 0
    n_ev = 0
    while i_out < n_out:
        while k < n_knots - 2 and knot_t[k + 1] <= t:
            k += 1
        d1 = (knot_d[k + 1] - knot_d[k]) / (knot_t[k + 1] - knot_t[k])
        d0 = knot_d[k] + d1 * (t - knot_t[k])
        t_next = out_t[i_out]
        if knot_t[k + 1] < t_next:
            t_next = knot_t[k + 1]
        remaining = t_next - t

        f1a = 0.0
        if has_air:
            eta1 = 0.0
            for j in range(4):
                eta1 += phi[s, 0, j] * xi[j]
            f1a = _air_force(air, eta1)

        # contact rule at the start of the step, with this segment's slope (profile kinks)
        _forcing(s, phi, k0, alpha, f2, d0, d1, f1a, f1s, g0, g1)
        _tip_kinematics(s, phi, w2[s], alpha, g0, g1, 0.0, xi, xid, d0, d1, pk)
        if _is_switched(1 - s, _indicator(1 - s, alpha, pk)):
            if n_ev < cap:
                ev_t[n_ev] = t
                ev_kind[n_ev] = 1 - s
            n_ev += 1
            s = _switch_state(s, phi, tomod, xi, xid, work[1], work[2])

        n_events_here = 0
        while remaining > 0.0:
            use_std = abs(remaining - h_std) <= 1e-12 * h_std
            if use_std:
                c_step = coef_std[s]
            else:
                for j in range(4):
                    mode_coefficients(w2[s, j], alpha, remaining, coef[j])
                c_step = coef
            _forcing(s, phi, k0, alpha, f2, d0, d1, f1a, f1s, g0, g1)
            _propagate(w2[s], alpha, c_step, g0, g1, remaining, xi, xid, xi_e, xid_e)
            if has_air:
                # corrector: F1 linear in time between its start and (predicted) end values
                eta1 = 0.0
                for j in range(4):
                    eta1 += phi[s, 0, j] * xi_e[j]
                f1s = (_air_force(air, eta1) - f1a) / remaining
                _forcing(s, phi, k0, alpha, f2, d0, d1, f1a, f1s, g0, g1)
                _propagate(w2[s], alpha, c_step, g0, g1, remaining, xi, xid, xi_e, xid_e)

            kind = 0 if s == 1 else 1
            _tip_kinematics(s, phi, w2[s], alpha, g0, g1, 0.0, xi, xid, d0, d1, pk0)
            _tip_kinematics(s, phi, w2[s], alpha, g0, g1, remaining, xi_e, xid_e, d0, d1, pk)
            f_end = _indicator(kind, alpha, pk)
            t_hi = -1.0
            f_hi = f_end
            if n_events_here < MAX_EVENTS_PER_STEP:
                if _is_switched(kind, f_end):
                    t_hi = remaining
                elif _may_switch_inside(kind, alpha, pk0, pk, remaining):
                    t_hi = _interior_switch(
                        kind,
                        s,
                        phi,
                        w2[s],
                        alpha,
                        g0,
                        g1,
                        remaining,
                        xi,
                        xid,
                        xi_e,
                        xid_e,
                        d0,
                        d1,
                        pk,
                        work,
                    )
                    f_hi = _indicator(kind, alpha, work[3])  # work[3] is left at t_hi
            if t_hi < 0.0:
                for j in range(4):
                    xi[j] = xi_e[j]
                    xid[j] = xid_e[j]
                break

            f_lo = _indicator(kind, alpha, pk0)
            tau = _find_root(
                kind,
                False,
                -1,
                s,
                phi,
                w2[s],
                alpha,
                g0,
                g1,
                0.0,
                t_hi,
                f_lo,
                f_hi,
                xi,
                xid,
                d0,
                d1,
                work,
            )
            for j in range(4):
                mode_coefficients(w2[s, j], alpha, tau, coef[j])
            _propagate(w2[s], alpha, coef, g0, g1, tau, xi, xid, xi_e, xid_e)
            for j in range(4):
                xi[j] = xi_e[j]
                xid[j] = xid_e[j]
            if n_ev < cap:
                ev_t[n_ev] = t + tau
                ev_kind[n_ev] = 1 - s
            n_ev += 1
            n_events_here += 1
            s = _switch_state(s, phi, tomod, xi, xid, work[1], work[2])
            t += tau
            d0 += d1 * tau
            f1a += f1s * tau
            remaining = t_next - t

        t = t_next
        if t >= out_t[i_out]:
            # written out here rather than through _to_physical: a row view per output
            # sample costs ~15 % of the stepper's speed
            for i in range(4):
                qi = 0.0
                vi = 0.0
                for j in range(4):
                    qi += phi[s, i, j] * xi[j]
                    vi += phi[s, i, j] * xid[j]
                out_q[i_out, i] = qi
                out_v[i_out, i] = vi
            out_contact[i_out] = s
            i_out += 1

    _to_physical(phi, s, xi, xid, q, v)
    status[0] = s
    status[1] = f1s
    return n_ev


@njit(cache=True)
def _to_physical(phi, s, xi, xid, q, v):
    """Physical coordinates and velocities (q, q') from the modal state of contact state s."""
    for i in range(4):
        qi = 0.0
        vi = 0.0
        for j in range(4):
            qi += phi[s, i, j] * xi[j]
            vi += phi[s, i, j] * xid[j]
        q[i] = qi
        v[i] = vi


@njit(cache=True)
def _switch_state(s, phi, tomod, xi, xid, q, v):
    """Re-express the modal state in the other contact state's modes (q, q' continuous);
    q and v are scratch arrays."""
    _to_physical(phi, s, xi, xid, q, v)
    s_new = 1 - s
    for j in range(4):
        a = 0.0
        b = 0.0
        for i in range(4):
            a += tomod[s_new, j, i] * q[i]
            b += tomod[s_new, j, i] * v[i]
        xi[j] = a
        xid[j] = b
    return s_new


@njit(cache=True)
def _may_switch_inside(kind, alpha, pk0, pk1, tau):
    """The cheap tests of _interior_switch: False if no switch can open and close inside the
    step (kinematics pk0 at its start, pk1 at its end, both on the unswitched side)."""
    p0 = pk0[0]
    dp0 = pk0[1]
    c0 = pk0[0] + alpha * pk0[1]
    dc0 = pk0[1] + alpha * pk0[2]
    p1 = pk1[0]
    dp1 = pk1[1]
    c1 = pk1[0] + alpha * pk1[1]
    dc1 = pk1[1] + alpha * pk1[2]
    if kind == 0:
        return dc0 < 0.0 and dc1 > 0.0 and _tangent_crossing(c0, dc0, c1, dc1, tau) <= 0.0
    if p0 <= 0.0 and p1 <= 0.0:
        return dp0 > 0.0 and dp1 < 0.0 and _tangent_crossing(p0, dp0, p1, dp1, tau) > 0.0
    if p0 > 0.0 and p1 > 0.0:
        return dc0 > 0.0 and dc1 < 0.0 and _tangent_crossing(c0, dc0, c1, dc1, tau) > 0.0
    return True  # p changes sign inside the step


@njit(cache=True)
def _interior_switch(kind, s, phi, w2s, alpha, g0, g1, tau, xi, xid, xi_e, xid_e, d0, d1, pk, work):
    """A switch that opens and closes inside the step: returns a switched time or -1.

    The indicator is on the unswitched side at both ends. If its derivative points towards
    the switch at the start and away from it at the end, it has an interior extremum, found
    as the root of the derivative, where it is tested. In the free state contact needs p > 0
    and c > 0 together: while p < 0 the watched quantity is p (at its maximum c = p), while
    p > 0 it is c; where p changes sign inside the step, the step is split at that root and
    each part is checked for its own case.
    """
    _tip_kinematics(s, phi, w2s, alpha, g0, g1, 0.0, xi, xid, d0, d1, pk)
    p_start = pk[0]
    dp_start = pk[1]
    c_start = pk[0] + alpha * pk[1]
    dc_start = pk[1] + alpha * pk[2]
    _tip_kinematics(s, phi, w2s, alpha, g0, g1, tau, xi_e, xid_e, d0, d1, pk)
    p_end = pk[0]
    dp_end = pk[1]
    c_end = pk[0] + alpha * pk[1]
    dc_end = pk[1] + alpha * pk[2]
    args = (s, phi, w2s, alpha, g0, g1)
    # Before any root finding: an extremum inside the step cannot reach beyond the point
    # where the end tangents cross (exact for a convex/concave arc), which settles almost
    # every step cheaply.
    if kind == 0:
        # in contact: an interior minimum of c = p + alpha p'
        if dc_start < 0.0 and dc_end > 0.0:
            if _tangent_crossing(c_start, dc_start, c_end, dc_end, tau) > 0.0:
                return -1.0
            return _test_extremum(3, True, 0, args, 0.0, tau, xi, xid, d0, d1, -dc_start,
                                  -dc_end, work)  # fmt: skip
        return -1.0
    if p_start <= 0.0 and p_end <= 0.0:
        if dp_start > 0.0 and dp_end < 0.0:
            if _tangent_crossing(p_start, dp_start, p_end, dp_end, tau) <= 0.0:
                return -1.0
            return _test_extremum(2, False, 1, args, 0.0, tau, xi, xid, d0, d1, dp_start,
                                  dp_end, work)  # fmt: skip
        return -1.0
    if p_start > 0.0 and p_end > 0.0:
        if dc_start > 0.0 and dc_end < 0.0:
            if _tangent_crossing(c_start, dc_start, c_end, dc_end, tau) <= 0.0:
                return -1.0
            return _test_extremum(3, False, 1, args, 0.0, tau, xi, xid, d0, d1, dc_start,
                                  dc_end, work)  # fmt: skip
        return -1.0
    if p_start <= 0.0:
        # p rises through zero with p' >= 0, so c = alpha p' >= 0 there: a touchdown at or
        # before that root (the root finder on min(p, c) takes it from here)
        t_p = _find_root(4, True, -1, s, phi, w2s, alpha, g0, g1, 0.0, tau, -p_start, -p_end,
                         xi, xid, d0, d1, work)  # fmt: skip
        value = _eval_indicator(1, s, phi, w2s, alpha, g0, g1, t_p, xi, xid, d0, d1, work)
        return t_p if _is_switched(1, value) else -1.0
    # p falls through zero inside: c may have peaked above zero while p was still positive
    t_p = _find_root(4, False, -1, s, phi, w2s, alpha, g0, g1, 0.0, tau, p_start, p_end,
                     xi, xid, d0, d1, work)  # fmt: skip
    _eval_indicator(4, s, phi, w2s, alpha, g0, g1, t_p, xi, xid, d0, d1, work)
    dp_tp = work[3][1]
    dc_tp = work[3][1] + alpha * work[3][2]
    if dc_start > 0.0 and dc_tp < 0.0:
        found = _test_extremum(3, False, 1, args, 0.0, t_p, xi, xid, d0, d1, dc_start, dc_tp,
                               work)  # fmt: skip
        if found >= 0.0:
            return found
    if dp_tp > 0.0 and dp_end < 0.0:  # p back above zero after the root, then down again
        return _test_extremum(2, False, 1, args, t_p, tau, xi, xid, d0, d1, dp_tp, dp_end,
                              work)  # fmt: skip
    return -1.0


@njit(cache=True)
def _tangent_crossing(f0, df0, f1, df1, tau):
    """Value where the tangents at both ends of [0, tau] cross (slopes of opposite sign)."""
    t_cross = (f1 - df1 * tau - f0) / (df0 - df1)
    if t_cross < 0.0:
        t_cross = 0.0
    elif t_cross > tau:
        t_cross = tau
    return f0 + df0 * t_cross


@njit(cache=True)
def _test_extremum(dkind, flip, kind, args, lo, hi, xi, xid, d0, d1, f_lo, f_hi, work):
    """Searches the root of the derivative (f_lo > 0 >= f_hi after the optional flip) on
    [lo, hi], testing the indicator at every trial point: a switched time, or -1."""
    s, phi, w2s, alpha, g0, g1 = args
    return _find_root(dkind, flip, kind, s, phi, w2s, alpha, g0, g1, lo, hi, f_lo, f_hi, xi,
                      xid, d0, d1, work)  # fmt: skip
