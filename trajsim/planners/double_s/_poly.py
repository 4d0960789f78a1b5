r"""Candidate roots of the double-S equation E(x) = 0, piece by piece, batched.

Normalised units (:math:`a_{max} = j_{max} = 1`). Side s of E is saturated,
:math:`\tau_s = \sigma_s (x - v_s) + 1`, or not, :math:`\tau_s = 2 u_s` with
:math:`u_s^2 = \sigma_s (x - v_s)`. The breakpoints :math:`v_s, v_s \pm 1` cut
:math:`[-v_{max}, v_{max}]` into at most 7 pieces with a fixed form each
(:math:`m_s = v_s + \epsilon x`):

- saturated side: :math:`\tfrac12 m_s \tau_s`, a quadratic in x;
- unsaturated side: :math:`m_s u_s = (1 + \epsilon) v_s u_s + \epsilon \sigma_s u_s^3`;
- both saturated: E is quadratic in x, solved in closed form;
- one saturated: E is a quartic in the other side's :math:`u`;
- neither: a cubic in :math:`u` when :math:`v_0 = v_f`, else
  :math:`\alpha u_0 + \beta u_f = \gamma` (:math:`\alpha = m_0, \beta = m_f,
  \gamma = D - c x`) squared twice,
  :math:`(\alpha^2 u_0^2 - \beta^2 u_f^2 - \gamma^2)^2 - 4 \beta^2 \gamma^2 u_f^2 = 0`, a sextic in x.

A piece is solved only if 0 lies in the sum of its terms' exact ranges (each
term is a quadratic or a cubic on an interval), a sound test that discards
nearly every piece of a typical problem; the survivors' quartics and sextics
go to one batched `numpy.linalg.eigvals` call (numpy's `roots` takes one
polynomial at a time). The caller polishes every candidate on the true E.
"""

from __future__ import annotations

import math

import numpy as np

from trajsim.planners.double_s._poly_batch import padd, pmul, quadratic_roots, real_roots

_TOL = 1e-9
"""Relative slack of the range test and of a root's membership of its piece."""


def _span(vals):
    """Elementwise (min, max) of three arrays."""
    a, b, c = vals
    return np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)


def _quad(a2, a1, a0, lo, hi):
    """Range (min, max) of a2 x^2 + a1 x + a0 (a2 != 0) on [lo, hi]."""
    xv = np.clip(-a1 / (2.0 * a2), lo, hi)
    vals = [a0 + x * (a1 + a2 * x) for x in (lo, hi, xv)]
    return _span(vals)


def _cubic(k1, k3, ulo, uhi):
    """Range (min, max) of k1 u + k3 u^3 (k3 != 0) on [ulo, uhi]."""
    uc = np.clip(np.sqrt(np.maximum(-k1 / (3.0 * k3), 0.0)), ulo, uhi)
    vals = [u * (k1 + k3 * u * u) for u in (ulo, uhi, uc)]
    return _span(vals)


def _sat_coeffs(v, sg, eps):
    r"""(a2, a1, a0) of :math:`\tfrac12 (v + \epsilon x)(\sigma (x - v) + 1)`."""
    return 0.5 * eps * sg, 0.5 * (sg * v + eps - eps * sg * v), 0.5 * v * (1.0 - sg * v)


def _pieces(D, v0, vf, vmax, eps, c):
    """Flat pieces (row, lo, hi, sides) whose range test passes."""
    n = D.size
    pts = np.concatenate(
        [-vmax[:, None], np.stack([v0 - 1, v0, v0 + 1, vf - 1, vf, vf + 1], axis=1), vmax[:, None]], axis=1
    )
    pts = np.sort(np.clip(pts, -vmax[:, None], vmax[:, None]), axis=1)
    rows, k = np.nonzero(pts[:, 1:] > pts[:, :-1])
    lo, hi = pts[rows, k], pts[rows, k + 1]
    mid = 0.5 * (lo + hi)
    cc = np.broadcast_to(c, (n,))[rows]
    dd = D[rows]
    lin = cc * lo - dd, cc * hi - dd
    smin, smax = np.minimum(*lin), np.maximum(*lin)
    mag = np.abs(dd) + np.abs(cc) * np.maximum(np.abs(lo), np.abs(hi))
    sides = []
    for v in (v0[rows], vf[rows]):
        sg = np.where(mid >= v, 1.0, -1.0)
        sat = np.abs(mid - v) >= 1.0
        tmin, tmax = _quad(*_sat_coeffs(v, sg, eps), lo, hi)
        ua, ub = (np.sqrt(np.maximum(sg * (p - v), 0.0)) for p in (lo, hi))
        umin, umax = np.minimum(ua, ub), np.maximum(ua, ub)
        k1 = (1.0 + eps) * v
        cmin, cmax = _cubic(k1, eps * sg, umin, umax)
        tmin, tmax = np.where(sat, tmin, cmin), np.where(sat, tmax, cmax)
        smin, smax = smin + tmin, smax + tmax
        mag = mag + np.maximum(np.abs(tmin), np.abs(tmax))
        sides.append((v, sg, sat, umin, umax))
    ok = (smin <= _TOL * mag) & (smax >= -_TOL * mag)
    keep = np.nonzero(ok)[0]
    sides = [tuple(a[keep] for a in s) for s in sides]
    return rows[keep], lo[keep], hi[keep], sides, cc[keep], dd[keep]


def _side_sum(x, v0, vf):
    """f(x), the distance of both velocity changes v0 -> x -> vf (min-time form of E + D)."""
    out = 0.0
    for v in (v0, vf):
        d = np.abs(x - v)
        out = out + 0.5 * (v + x) * np.where(d >= 1.0, d + 1.0, 2.0 * np.sqrt(d))
    return out


def middle_bound(v0, vf, f_ends):
    r"""A bound on :math:`|f|` where f may not be monotone, :math:`|x| \le w = \max(|v_0|, |v_f|)`.

    :math:`\tau(d) \le d + 1` bounds each side by :math:`(|x^2 - v^2| + |x + v|)/2`, so
    :math:`|f| \le w^2 + 2w` there (plus a rounding slack); outside, f increases. A row with
    D beyond the bound has at most one root, on the outer side of D's sign.

    Returns:
        The bound with its slack, and the slack (both (N,)); `f_ends` (N, 2) are
        f(+vmax), f(-vmax), whose size sets the slack.
    """
    w = np.maximum(np.abs(v0), np.abs(vf))
    mid = w * w + 2.0 * w
    slack = _TOL * (np.abs(f_ends[:, 0]) + np.abs(f_ends[:, 1]) + mid)
    return mid + slack, slack


def _outer_roots(D, v0, vf, vmax, live, bound):
    r"""Rows whose only root is on the outer piece where both sides saturate, and its candidates.

    For :math:`D > w^2 + 2w` every root lies where f increases, :math:`x \ge \max(v_0, v_f, 0)`,
    so there is one; if moreover :math:`D \ge f(p)` with :math:`p = \max(v_0 + 1, v_f + 1, 0)`
    it lies in :math:`[p, v_{max}]`, where both changes saturate and f is the quadratic
    :math:`x^2 + x + \tfrac12 (v_0 - v_0^2 + v_f - v_f^2)`. Mirrored for :math:`D < -(w^2 + 2w)`.
    Most rows that reach no cruise are settled so, without building their seven pieces.

    Returns:
        The mask (N,) of rows settled, and flat (row, x) candidates inside their piece.
    """
    fast = np.zeros(D.size, bool)
    rows, xs = [], []
    for sg in (1.0, -1.0):
        idx = np.nonzero(live & (sg * D > bound))[0]
        if idx.size == 0:  # empty arrays still cost a numpy call each
            continue
        a, b, d, vm = v0[idx], vf[idx], D[idx], vmax[idx]
        p = sg * np.maximum(np.maximum(sg * a, sg * b) + 1.0, 0.0)  # max(v0 + 1, vf + 1, 0), mirrored
        ok = (sg * p < vm) & (sg * (d - _side_sum(p, a, b)) >= 0.0)
        idx, a, b, d, vm, p = idx[ok], a[ok], b[ok], d[ok], vm[ok], p[ok]
        if idx.size == 0:
            continue
        fast[idx] = True
        sgs = np.full(idx.size, sg)
        ca, cb = _sat_coeffs(a, sgs, 1.0), _sat_coeffs(b, sgs, 1.0)
        x = quadratic_roots(ca[0] + cb[0], ca[1] + cb[1], ca[2] + cb[2] - d)
        lo, hi = (p, vm) if sg > 0 else (-vm, p)
        tol = _TOL * (1.0 + np.abs(p) + vm)
        r, j = np.nonzero((x >= (lo - tol)[:, None]) & (x <= (hi + tol)[:, None]))
        rows.append(idx[r])
        xs.append(x[r, j])
    return fast, rows, xs


def ends_distance(v0, vf, vmax):
    """f(+vmax), f(-vmax) (N, 2) as `candidate_roots` computes them when the caller has none."""
    return np.stack([_side_sum(s * vmax, v0, vf) for s in (1.0, -1.0)], axis=1)


def may_have_roots(D, v0, vf, f_ends):
    r"""Rows (mask (N,)) where f(x) = D may have a root on :math:`[-v_{max}, v_{max}]`, and `middle_bound`.

    f increases beyond :math:`\max(v_0, v_f, 0)` and below :math:`\min(v_0, v_f, 0)` and is
    bounded by :math:`w^2 + 2w` between (`middle_bound`), so a root needs
    :math:`\min(f(-v_{max}), -w^2 - 2w) \le D \le \max(f(v_{max}), w^2 + 2w)` (with slack).
    """
    top, bottom = f_ends[:, 0], f_ends[:, 1]
    mid, slack = middle_bound(v0, vf, f_ends)
    return (np.maximum(top + slack, mid) >= D) & (np.minimum(bottom - slack, -mid) <= D), mid


def candidate_roots(D, v0, vf, vmax, eps: float, c, f_ends=None):
    """Candidate roots x of E as flat arrays (row, x), before polishing.

    `f_ends` (N, 2): f(+vmax), f(-vmax) of the minimum-time equation, when the caller has them.
    """
    live = np.arange(D.size)
    if eps == 1.0:
        # f is increasing for x >= max(v0, vf, 0) and for x <= min(v0, vf, 0), and between them
        # (|x| <= w) |f| <= w^2 + 2 w, as tau(d) <= d + 1 bounds each side by (|x^2 - v^2| + |x + v|) / 2.
        # So a root needs f(-vmax) or -w^2 - 2w <= D <= f(vmax) or w^2 + 2w: this settles most long
        # motions (they cruise at +-vmax) before any piece is built, and `_outer_roots` most of
        # the others.
        if f_ends is None:
            f_ends = ends_distance(v0, vf, vmax)
        live, mid = may_have_roots(D, v0, vf, f_ends)
        fast, out_rows, out_x = _outer_roots(D, v0, vf, vmax, live, mid)
        live = np.nonzero(live & ~fast)[0]
        c = np.broadcast_to(c, D.shape)[live]
        D, v0, vf, vmax = D[live], v0[live], vf[live], vmax[live]
    else:
        out_rows, out_x = [], []
    rows, lo, hi, (s0, sf), cc, dd = _pieces(D, v0, vf, vmax, eps, c)
    rows = live[rows]
    tol = _TOL * (1.0 + np.abs(lo) + np.abs(hi))

    def emit(mask, x):
        """Keep the candidates x (m, r) of the pieces `mask` that lie in their piece."""
        idx = np.nonzero(mask)[0]
        inside = (x >= lo[idx, None] - tol[idx, None]) & (x <= hi[idx, None] + tol[idx, None])
        r, j = np.nonzero(inside)
        out_rows.append(rows[idx[r]])
        out_x.append(x[r, j])

    both = s0[2] & sf[2]
    if np.any(both):
        m = np.nonzero(both)[0]
        a0, af = (_sat_coeffs(s[0][m], s[1][m], eps) for s in (s0, sf))
        emit(both, quadratic_roots(a0[0] + af[0], a0[1] + af[1] + cc[m], a0[2] + af[2] - dd[m]))
    polys, kinds = [], []  # (mask, coefficient list, (side v, sigma) or None for x)
    for tri, trap in ((s0, sf), (sf, s0)):
        mask = trap[2] & ~tri[2]
        if np.any(mask):
            m = np.nonzero(mask)[0]
            p2, p1, p0 = _sat_coeffs(trap[0][m], trap[1][m], eps)
            p1, p0 = p1 + cc[m], p0 - dd[m]
            vt, st = tri[0][m], tri[1][m]
            k = [p0 + vt * (p1 + p2 * vt), (1.0 + eps) * vt, (p1 + 2.0 * p2 * vt) * st, eps * st, p2 + 0 * vt]
            polys.append((mask, k))
            kinds.append((vt, st))
    neither = ~s0[2] & ~sf[2]
    for equal in (True, False):
        mask = neither & ((s0[0] == sf[0]) == equal)
        if not np.any(mask):
            continue
        m = np.nonzero(mask)[0]
        V0, VF, sg0, sgf, C, DD = s0[0][m], sf[0][m], s0[1][m], sf[1][m], cc[m], dd[m]
        if equal:
            k = [C * V0 - DD, 2.0 * (1.0 + eps) * V0, C * sg0, 2.0 * eps * sg0]
            polys.append((mask, k))
            kinds.append((V0, sg0))
            continue
        alpha, beta, gamma = [V0, eps + 0 * V0], [VF, eps + 0 * V0], [DD, -C]
        u0, uf = [-sg0 * V0, sg0], [-sgf * VF, sgf]
        bb, gg = pmul(beta, beta), pmul(gamma, gamma)
        r = padd(pmul(pmul(alpha, alpha), u0), [-a for a in pmul(bb, uf)], [-a for a in gg])
        e = padd(pmul(r, r), [-4.0 * a for a in pmul(pmul(bb, gg), uf)])
        polys.append((mask, e))
        kinds.append(None)
    if polys:
        width = max(len(k) for _, k in polys)
        coeffs = np.zeros((sum(int(m.sum()) for m, _ in polys), width))
        start = 0
        for mask, k in polys:
            n = int(mask.sum())
            coeffs[start : start + n, : len(k)] = np.stack(np.broadcast_arrays(*k), axis=1)
            start += n
        roots = real_roots(coeffs)
        start = 0
        for (mask, _), kind in zip(polys, kinds, strict=True):
            n = int(mask.sum())
            z = roots[start : start + n]
            start += n
            if kind is not None:  # z is u >= 0: back to x
                v, sg = kind
                z = np.where(z >= -1e-7, v[:, None] + sg[:, None] * z * z, np.nan)
            emit(mask, z)
    if not out_rows:
        return np.zeros(0, int), np.zeros(0)
    return np.concatenate(out_rows), np.concatenate(out_x)


_FLOAT_BISECT_ROWS = 8
"""Up to this many rows `start_roots` bisects in plain floats: its 80 steps cost ~15 numpy calls
each in arrays, for what is usually one row (the same operations in the same order: the same bits)."""


def _bisect_start(p: float, a: float, b: float, dd: float, s0: float, hi: float, sg: float,
                  steps: int) -> float:
    """`start_roots`' bisection in u for one row, in floats (`_side_sum` written out, same order)."""
    lo = 0.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        x = p + sg * mid * mid
        val = 0.0
        for v in (a, b):
            d = abs(x - v)
            val = val + 0.5 * (v + x) * (d + 1.0 if d >= 1.0 else 2.0 * math.sqrt(d))
        e = val - dd
        same = (1.0 if e > 0.0 else -1.0 if e < 0.0 else 0.0 if e == 0.0 else math.nan) == s0
        if same:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


_START_SPAN = 1e-8
r"""Relative reach (of 1 + p^2) beyond a branch start p in which `start_roots` bisects.

E's residual test (`_profiles`) loses roots at :math:`p \pm \epsilon` once the
rounding of x moves f by more than its tolerance, :math:`|p|^2 10^{-16} / \sqrt\epsilon \gtrsim
10^{-11} |p|`, i.e. for :math:`\epsilon \lesssim 10^{-10} p^2`: this reach covers those 100 times over.
"""


def start_roots(D, v0, vf, vmax, steps: int = 80):
    r"""Roots of f(x) = D just beyond the branch starts :math:`\max(v_0, v_f)` (up) and :math:`\min` (down).

    There f grows like :math:`\sqrt{|x - p|}`: a root at :math:`x = p \pm \epsilon` with tiny
    :math:`\epsilon` sits where x itself cannot be rounded finely enough for E's residual test,
    so polishing in x loses it, and with it a duration :math:`g = \tau(|v_0 - v_f|) + O(\sqrt\epsilon)`
    that is well defined. Here the sign change of f - D over :math:`[p, p \pm h]` is bisected in
    :math:`u = \sqrt{|x - p|}` instead (a root is bracketed, so no residual test is needed).
    Only rows with D within a bound of :math:`f(p)` (the same at both starts) are looked at.

    Returns:
        Flat (row, x) candidates.
    """
    d = np.abs(v0 - vf)
    f_start = 0.5 * (v0 + vf) * np.where(d >= 1.0, d + 1.0, 2.0 * np.sqrt(d))
    w = np.maximum(np.abs(v0), np.abs(vf))
    h = _START_SPAN * (1.0 + w * w)
    step = 2.0 * np.sqrt(h) + h  # the most a change time tau moves over h
    # |f(p +- h) - f(p)| <= h (tau_0 + tau_f + 2 step) / 2 + (|v0| + |vf| + 2 |p| + 2 h) step / 2, doubled
    bound = h * (d + 2.0 + 2.0 * step) + (4.0 * w + 2.0 * h) * step
    near = np.nonzero(np.abs(f_start - D) <= bound)[0]
    if near.size == 0:  # nearly always
        return np.zeros(0, int), np.zeros(0)
    rows, xs = [], []
    for sg in (1.0, -1.0):
        a, b, dd, vm, hh = v0[near], vf[near], D[near], vmax[near], h[near]
        p = sg * np.maximum(sg * a, sg * b)
        hh = np.minimum(hh, np.maximum(vm - sg * p, 0.0))
        at = _side_sum(p, a, b) - dd
        ok = (hh > 0.0) & (at * (_side_sum(p + sg * hh, a, b) - dd) < 0.0)
        if not np.any(ok):
            continue
        p, a, b, dd, s0 = p[ok], a[ok], b[ok], dd[ok], np.sign(at[ok])
        hi = np.sqrt(hh[ok])
        if p.size <= _FLOAT_BISECT_ROWS:
            cols = (y.tolist() for y in (p, a, b, dd, s0, hi))
            u = np.array([_bisect_start(*z, sg, steps) for z in zip(*cols, strict=True)])
        else:
            lo = np.zeros(p.size)
            for _ in range(steps):
                mid = 0.5 * (lo + hi)
                same = np.sign(_side_sum(p + sg * mid * mid, a, b) - dd) == s0
                lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
            u = 0.5 * (lo + hi)
        rows.append(near[ok])
        xs.append(p + sg * u * u)
    if not rows:
        return np.zeros(0, int), np.zeros(0)
    return np.concatenate(rows), np.concatenate(xs)
