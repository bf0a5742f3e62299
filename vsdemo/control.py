"""Control laws: from the feature error to a joint (or twist) velocity.

Every law has the signature ``law(J, J_d, xi, xi_d, K) -> θ̇`` with J the current stacked
Jacobian (eq. 5), J_d = J(θ_d) the one at the desired pose, ξ and ξ_d the feature vectors and
K a positive gain (scalar or matrix). The error is always ξ − ξ_d.

- ``transpose-desired`` is the paper's law: θ̇ = −K z, z = J_dᵀ(ξ − ξ_d) (eqs. 15–16). With a
  scalar K each singular direction of J decays at rate K·σᵢ², so the slowest has time
  constant 1/(K·β_min²): conditioning sets the speed. ``gain_matrix`` gives the constant
  matrix K the loop uses.
- ``pinv-*`` laws equalise the rates but multiply image noise by up to 1/β_min (eq. 12).
- ``dls`` is damped least squares: bounded at an exactly singular J.

Non-finite inputs give a zero command (the arm holds) instead of NaN. Pure numpy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]
Law = Callable[..., Array]

#: Singular values below this fraction of the largest are treated as zero by pinv laws.
RCOND = 1e-6
#: Damping of ``dls``, in the units of J's singular values.
DAMPING = 0.05
#: μ of ``gain_matrix``: directions of J_d with σ ≫ μ converge at the rate k, those with σ ≪ μ
#: at k·σ²/μ². Normalised image units per joint unit.
MU = 0.05


def _gain(K: float | ArrayLike, x: Array) -> Array:
    K = np.asarray(K, dtype=float)
    return K * x if K.ndim == 0 else K @ x


def _error(xi: ArrayLike, xi_d: ArrayLike) -> Array:
    return np.asarray(xi, dtype=float).reshape(-1) - np.asarray(xi_d, dtype=float).reshape(-1)


def damped_pinv(J: ArrayLike, damping: float = 0.0, rcond: float = RCOND) -> Array:
    """J⁺ through the SVD: σ/(σ² + λ²) on the kept singular values, 0 on the rest."""
    J = np.asarray(J, dtype=float)
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    keep = s > rcond * (s[0] if s.size else 0.0)
    inv = np.zeros_like(s)
    inv[keep] = s[keep] / (s[keep] ** 2 + damping**2)
    return (Vt.T * inv) @ U.T


def gain_matrix(J_d: ArrayLike, k: float, mu: float = MU) -> Array:
    """A constant positive definite K for the transpose laws: K = k (J_dᵀJ_d + μ²I)⁻¹.

    The paper allows any constant positive definite K in θ̇ = −K z (eq. 16). A scalar K cannot
    work at video rate here: J_d's condition number is in the hundreds, and a K that keeps the
    fastest direction stable leaves the slowest one frozen. This K gives every direction with
    σᵢ ≫ μ the rate k, and every direction with σᵢ ≪ μ the rate k·σᵢ²/μ²: the slowest mode
    still has τ ≈ 1/(K_eff·β_min²) with K_eff = k/μ², which is the paper's point.
    """
    J_d = np.asarray(J_d, dtype=float)
    m = J_d.shape[1]
    if not np.isfinite(J_d).all():
        return np.zeros((m, m))
    return k * np.linalg.inv(J_d.T @ J_d + mu**2 * np.eye(m))


def _finite(*arrays: ArrayLike) -> bool:
    return all(np.isfinite(np.asarray(a, dtype=float)).all() for a in arrays)


def _safe(law: Law) -> Law:
    """Wrap a law so non-finite inputs or outputs give a zero command, never NaN."""

    def wrapped(
        J: ArrayLike, J_d: ArrayLike, xi: ArrayLike, xi_d: ArrayLike, K: float | ArrayLike
    ) -> Array:
        m = np.asarray(J).shape[1]
        if not _finite(J, J_d, xi, xi_d, K):
            return np.zeros(m)
        out = law(np.asarray(J, float), np.asarray(J_d, float), _error(xi, xi_d), K)
        return out if np.isfinite(out).all() else np.zeros(m)

    wrapped.__name__ = law.__name__
    wrapped.__doc__ = law.__doc__
    return wrapped


@_safe
def transpose_desired(J: Array, J_d: Array, e: Array, K: float | ArrayLike) -> Array:
    """The paper's law, θ̇ = −K J_dᵀ (ξ − ξ_d) (eqs. 15–16)."""
    return -_gain(K, J_d.T @ e)


@_safe
def transpose_current(J: Array, J_d: Array, e: Array, K: float | ArrayLike) -> Array:
    """θ̇ = −K Jᵀ (ξ − ξ_d): the gradient of ½‖ξ − ξ_d‖² at the current pose."""
    return -_gain(K, J.T @ e)


@_safe
def pinv_current(J: Array, J_d: Array, e: Array, K: float | ArrayLike) -> Array:
    """θ̇ = −K J⁺ (ξ − ξ_d), with the exact (e.g. stereo) Jacobian."""
    return -_gain(K, damped_pinv(J) @ e)


@_safe
def pinv_desired(J: Array, J_d: Array, e: Array, K: float | ArrayLike) -> Array:
    """θ̇ = −K J_d⁺ (ξ − ξ_d): the conventional law, J computed once at the goal."""
    return -_gain(K, damped_pinv(J_d) @ e)


@_safe
def pinv_mean(J: Array, J_d: Array, e: Array, K: float | ArrayLike) -> Array:
    """θ̇ = −K ((J + J_d)/2)⁺ (ξ − ξ_d)."""
    return -_gain(K, damped_pinv(0.5 * (J + J_d)) @ e)


@_safe
def dls(J: Array, J_d: Array, e: Array, K: float | ArrayLike) -> Array:
    """Damped least squares, θ̇ = −K (JᵀJ + λ²I)⁻¹ Jᵀ (ξ − ξ_d): bounded where J is singular."""
    return -_gain(K, damped_pinv(J, damping=DAMPING, rcond=0.0) @ e)


LAWS: dict[str, Law] = {
    "transpose-desired": transpose_desired,
    "transpose-current": transpose_current,
    "pinv-current": pinv_current,
    "pinv-desired": pinv_desired,
    "pinv-mean": pinv_mean,
    "dls": dls,
}


def get_law(name: str) -> Law:
    """The law called ``name``; a ValueError lists the choices otherwise."""
    try:
        return LAWS[name]
    except KeyError:
        raise ValueError(f"unknown control law {name!r}; choose one of {', '.join(LAWS)}") from None


def saturate(qdot: ArrayLike, limit: float | ArrayLike) -> Array:
    """Scale θ̇ uniformly so no joint exceeds its limit; the direction is kept."""
    qdot = np.asarray(qdot, dtype=float)
    limit = np.broadcast_to(np.asarray(limit, dtype=float), qdot.shape)
    if not np.isfinite(qdot).all():
        return np.zeros_like(qdot)
    ratio = np.max(np.abs(qdot) / limit) if qdot.size else 0.0
    return qdot / ratio if ratio > 1.0 else qdot
