"""The position filter's per-channel covariance (plain floats), split from the filter
(:mod:`mavfc.lib.position_kf_state`, :mod:`mavfc.lib.position_estimator`) to keep those files
readable; the model and the prediction's equations are documented in the first, the measurement
rows in the second."""

from __future__ import annotations

_P_MIN = 1e-12  # floor on variances: keeps P positive despite round-off


class _Cov:
    """Symmetric covariance of one channel: n = 3 (p, v, b) or 4 (p, v, b, c)."""

    __slots__ = ("n", "P")

    def __init__(self, n: int, diag: tuple[float, ...]) -> None:
        self.n = n
        self.P = [[0.0] * n for _ in range(n)]
        for i, d in enumerate(diag):
            self.P[i][i] = d

    def predict(self, dt: float, qa: float, qb: float, qc: float) -> None:
        """``P <- F P F^T + Q`` written out (F is sparse: see :mod:`mavfc.lib.position_kf_state`)."""
        P = self.P
        r0, r1, r2 = P[0], P[1], P[2]
        pp, pv, pb = r0[0], r0[1], r0[2]
        vv, vb = r1[1], r1[2]
        bb = r2[2]
        h = dt
        h2 = 0.5 * dt * dt
        # A = F P (first two rows; rows b and c are unchanged)
        a00 = pp + h * pv - h2 * pb
        a01 = pv + h * vv - h2 * vb
        a02 = pb + h * vb - h2 * bb
        a11 = vv - h * vb
        a12 = vb - h * bb
        # P' = A F^T, plus Q
        n00 = a00 + h * a01 - h2 * a02 + qa * h * h * h / 3.0
        n01 = a01 - h * a02 + qa * h2
        n11 = a11 - h * a12 + qa * h
        r0[0] = n00
        r0[1] = r1[0] = n01
        r0[2] = r2[0] = a02
        r1[1] = n11
        r1[2] = r2[1] = a12
        r2[2] = bb + qb * h
        if self.n == 4:
            r3 = P[3]
            pc, vc, bc = r0[3], r1[3], r2[3]
            n03 = pc + h * vc - h2 * bc
            n13 = vc - h * bc
            r0[3] = r3[0] = n03
            r1[3] = r3[1] = n13
            r3[3] += qc * h

    def innovation_var(self, hv: tuple[float, ...], r: float) -> tuple[list[float], float]:
        """``(P h^T, S)`` for the measurement row ``hv`` with noise variance ``r``."""
        P, n = self.P, self.n
        ph = [sum(P[i][j] * hv[j] for j in range(n)) for i in range(n)]
        return ph, sum(hv[i] * ph[i] for i in range(n)) + r

    def update(self, ph: list[float], s: float) -> None:
        """``P <- P - (P h^T)(P h^T)^T / S`` (= ``P - S K K^T``, symmetric by construction)."""
        P, n = self.P, self.n
        inv = 1.0 / s
        for i in range(n):
            row, pi = P[i], ph[i] * inv
            for j in range(n):
                row[j] -= pi * ph[j]
        for i in range(n):
            if P[i][i] < _P_MIN:
                P[i][i] = _P_MIN

    def reset_state(self, i: int, var: float) -> None:
        """Forget what is known about state ``i`` (after a reset): no correlations, variance ``var``."""
        for j in range(self.n):
            self.P[i][j] = self.P[j][i] = 0.0
        self.P[i][i] = var
