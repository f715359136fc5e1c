"""Cheap exact certificates for the static-equilibrium test, tried before the NNLS of the contact wrench cone.

:func:`clamber.physics.statics.is_static_equilibrium` decides whether the unit
gravito-inertial wrench ``w = [0, 0, 1, 0, 0, 0]`` (torques about the CoM) lies
in the contact wrench cone ``{G λ : λ ≥ 0}`` (Caron, Pham & Nakamura 2015). Its
non-negative least squares costs most of a check; two certificates settle most
CoMs without it, each a proof, so the verdict is the NNLS's:

* **Vertical support** (feasible). Where the world vertical lies in a
  contact's friction pyramid, a vertical force at each of its corners is
  admissible; if the CoM's XY lies strictly inside the convex hull of the XY
  of those corners, convex weights ``α`` with ``Σ α_i p_i = c`` give forces
  ``α_i e_z`` whose sum is the weight and whose torque about the CoM is 0 —
  the classic support-polygon criterion (Bretl & Lall 2008, §III), exact for
  this subset of the contacts.
* **Separating hyperplane** (infeasible). By Farkas' lemma ``w`` is outside
  the cone iff some ``y`` has ``yᵀ G ≤ 0`` and ``yᵀ w > 0``; then every
  ``λ ≥ 0`` has ``‖G λ − w‖ ≥ yᵀ w / ‖y‖``, so the NNLS residual exceeds the
  tolerance when that bound does. The candidates tried are ``y = [0, 0, δ,
  −u]`` with ``u`` horizontal (tipping about a horizontal axis through the
  CoM, against at most a vertical force ``δ``), for a fan of axes; the best
  ``δ`` for each axis follows in closed form from the generators.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from clamber.model.geometry import FloatArray

AXES = 32
"""Horizontal tipping axes tried by :func:`separated`."""

_ANGLES = 2.0 * math.pi * np.arange(AXES) / AXES
_V = np.column_stack([np.cos(_ANGLES), np.sin(_ANGLES)])                 # outward directions v
_U = np.column_stack([-np.sin(_ANGLES), np.cos(_ANGLES)])                # tipping axes u = e_z × v (XY)


def tipping_terms(generators: FloatArray) -> FloatArray | None:
    """Per-axis terms (k·AXES×4) of one contact's generators for :func:`separated`, computed with the contact.

    For generators ``[f; τ]`` (torques about the world origin) that all push up
    (``f_z > 0``), row ``j·AXES + i`` is ``((u_i·τ_j)/f_z,j, −(v_i·f_j)/f_z,j, v_i,x, v_i,y)``,
    so that its product with ``(1, height, c_x, c_y)`` is the tipping bound of
    column ``j`` about axis ``i`` through ``(c_x, c_y, height)``. None when some
    generator does not push up (a palm on a wall): the certificate then does not apply.
    """
    fz = generators[2]
    if float(fz.min()) <= 1e-12:
        return None
    k = generators.shape[1]
    terms = np.empty((k, AXES, 4))
    terms[:, :, 0] = ((_U @ generators[3:5]) / fz).T
    terms[:, :, 1] = (-(_V @ generators[0:2]) / fz).T
    terms[:, :, 2:] = _V[None, :, :]
    terms = terms.reshape(k * AXES, 4)
    terms.setflags(write=False)
    return terms


def vertical_support(patches: Sequence[object], com: FloatArray) -> bool:
    """Whether vertical corner forces on the contacts whose pyramid contains the vertical hold the CoM.

    ``patches`` are :class:`clamber.physics.statics.ContactPatch`; ``com`` the CoM XY (m).
    True is a proof of equilibrium; False proves nothing. The CoM must be strictly
    inside the hull: no gap of π or more between the directions to the corners.
    Plain Python: for the ≤ 16 corners of a stance it is several times cheaper than NumPy's call overhead.
    """
    cx, cy = float(com[0]), float(com[1])
    angles = []
    for patch in patches:
        if patch.holds_vertical:  # type: ignore[attr-defined]
            for x, y in patch.corner_points:  # type: ignore[attr-defined]
                dx, dy = x - cx, y - cy
                if abs(dx) + abs(dy) < 1e-12:                   # the CoM on a corner: no direction
                    return False
                angles.append(math.atan2(dy, dx))
    if len(angles) < 3:
        return False
    angles.sort()
    widest = 2.0 * math.pi - (angles[-1] - angles[0])
    for k in range(1, len(angles)):
        gap = angles[k] - angles[k - 1]
        if gap > widest:
            widest = gap
    return widest < math.pi - 1e-9


def separated(patches: Sequence[object], com: FloatArray, height: float, margin: float) -> bool:
    """Whether a tipping hyperplane keeps the unit weight more than ``margin`` from the wrench cone.

    Parameters
    ----------
    patches
        :class:`clamber.physics.statics.ContactPatch` with their :func:`tipping_terms`.
    com
        CoM XY (m).
    height
        Height (m) of the torque point ``r = (c_x, c_y, height)`` (the caller's residual uses the same).
    margin
        Residual (normalised wrench units) to prove.

    Returns
    -------
    bool
        True proves ``min_{λ≥0} ‖G λ − w‖ > margin``; False proves nothing (also when a
        contact has generators that do not push up).

    Notes
    -----
    About ``r`` the torque is ``τ − r × f`` and ``u·(r × f) = height·(v·f) − (v·c) f_z``, so for
    each axis the largest admissible ``δ`` is ``min_j [(u·τ_j) − height (v·f_j)]/f_z,j + v·c``, and
    ``y`` bounds the residual by ``δ/√(δ²+1)``.
    """
    terms = []
    for patch in patches:
        if patch.tipping_terms is None:  # type: ignore[attr-defined]
            return False
        terms.append(patch.tipping_terms)  # type: ignore[attr-defined]
    joined = terms[0] if len(terms) == 1 else np.concatenate(terms)
    bounds = joined @ np.array([1.0, height, com[0], com[1]])          # δ bound per (column, axis)
    best = float(bounds.reshape(-1, AXES).min(axis=0).max())
    return best > 0.0 and best / math.sqrt(best * best + 1.0) > margin
