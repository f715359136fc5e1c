"""Fixed-timing centroidal momentum optimization (Ch. VI §6.3; Ponton et al. 2018).

The motion is split into *phases*, each a fixed set of contacts held for a
whole number of time steps ``dt`` (0.2 s). Per time step ``t`` the variables
are the CoM ``r_t`` (m), the linear momentum ``l_t`` (kg m/s) and the angular
momentum ``k_t`` about the CoM (kg m²/s), and for each contact ``e`` held
during the step its force ``f_e`` (in the contact frame, normalised by the
robot weight ``W = M·9.81`` as in Ponton's momentumopt), its CoP ``z_e`` (the
contact-frame ``x, y`` of the point the force acts at, m) and its torque about
the CoP ``τ_e`` (along the contact normal, normalised by ``W``, m).

Dynamics (Eq. 6.3), discretised per step (symplectic Euler)::

    l_{t+1} = l_t + dt (M g + W Σ_e R_e f_e)
    r_{t+1} = r_t + dt l_{t+1} / M
    k_{t+1} = k_t + dt W Σ_e [(T_e(z_e) − r̄_t) × R_e f_e + τ_e n_e],   r̄_t = (r_t + r_{t+1}) / 2

with ``T_e(z) = c_e + R_e [z, 0]`` (``c_e`` the footprint centre, ``R_e`` the
contact frame). Constraints: the friction cone ``‖(f_x, f_y)‖ ≤ μ f_z`` (a
second-order cone, μ = 0.5), the CoP inside the footprint rectangle
(``|z_x| ≤ l_x/2, |z_y| ≤ l_y/2``), a torsional limit ``|τ| ≤ μ ρ f_z``, loose
kinematic limits (the CoM within a sphere of each contact held, at least
``min_height`` above each foot held — momentumopt's "max end-effector
lengths" and "min relative height"), a box on the final CoM about the last
feet mid-point (§6.3), and for a whole sequence zero final velocity. A capture
problem (§7.3) asks the motion to end at rest (``terminal_rest``): ``l = k = 0``
at the last two samples, so the last step holds the robot in static
equilibrium; ``l_{T-1} = 0`` is a linear row, the rows ``k_{T-1} = k_T = 0``
join the linearised angular-momentum rows of every SCP solve, so they hold to
the linearisation error and the exactly integrated ``k`` of the result is what
a caller checks.

Objective: the weighted sum of squared norms of ``l, l̇, k, k̇, f_e, τ_e``, of
the lateral contact force ``f_l`` (Eq. 6.4) and of the weighted CoP ``z_w``
(Eq. 6.5), weights of §6.7 (0.2, 0.01, 1, 0.3, 0.01, 1, 10, 1), summed over
the time steps (no ``dt`` factor); momenta in SI units, forces and torques
normalised by the weight.

Convexification. The only non-convex terms are the bilinear products
``(T_e(z_e) − r) × f_e`` in the angular-momentum equation. Because ``k`` is
a free variable (penalised, never bounded), that equation only *defines*
``k``: the feasible set of ``(r, l, f, z, τ)`` is exactly that of the convex
constraints. Hence

* feasibility is decided exactly by one convex solve (clarabel's primal
  infeasibility certificate), never by a large cost;
* the objective is improved by sequential convex programming: linearise the
  bilinear terms at the current iterate (first-order Taylor,
  ``a × b ≈ ā × b + a × b̄ − ā × b̄``), solve the convex QP/SOCP, re-evaluate
  the *true* objective by integrating ``k`` exactly, and keep the step while
  it lowers it; once a full step fails, steps are taken inside a box trust
  region on ``r, z, f`` that shrinks on failure and grows on success, until
  the relative improvement is below ``tolerance`` (typically 2–4 solves);
* the returned trajectory is the accepted iterate with ``k`` integrated
  exactly, so Eq. 6.3 holds to the solver's equality tolerance for ``r, l``
  and to rounding for ``k``, whatever the number of iterations.

Stances enter through :func:`contact_specs` (a stance's contacts, μ the
lesser of the settings' and the surface's) and :func:`nominal_com` (the CoM
of a stance at rest); :func:`dynamics_document` writes a feasible result as
the SPEC §2 ``dynamics`` block. Ch. VI labels transitions with this module
(``clamber_dynamics``) and Ch. VII labels capture problems with it; it
depends on numpy, scipy and clarabel only.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

import clarabel
import numpy as np
import scipy.sparse as sp

from clamber.model.types import FEET

if TYPE_CHECKING:
    from clamber.model.robot import RobotModel
    from clamber.model.types import Environment, Stance

GRAVITY = 9.81
_G = np.array([0.0, 0.0, -GRAVITY])
_E = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])


@dataclass(frozen=True)
class ContactSpec:
    """A contact held during a phase.

    Footprint centre (m), frame ``R_world_contact`` (z = surface normal), size
    ``(l_x, l_y)`` (m), whether it is a foot (kinematic limits), and its
    Coulomb coefficient (``None``: the settings' μ).
    """

    end_effector: str
    position: np.ndarray
    rotation: np.ndarray
    size: tuple[float, float]
    foot: bool = True
    friction: float | None = None


@dataclass(frozen=True)
class Phase:
    """Contacts held for ``steps`` time steps; ``label`` is kept per step (the plan's stance index)."""

    contacts: tuple[ContactSpec, ...]
    steps: int
    label: int = 0


@dataclass
class OptimizerSettings:
    """Parameters of §6.3/§6.7 and the kinematic limits (defaults for Talos).

    Attributes
    ----------
    dt
        Time step (s).
    friction
        Coulomb coefficient μ of every contact (0.5 in §6.7).
    w_lmom, w_lmom_rate, w_amom, w_amom_rate, w_force, w_torque, w_lateral, w_cop
        Objective weights of l, l̇, k, k̇, f_e, τ_e, f_l (Eq. 6.4), z_w (Eq. 6.5).
    leg_length, leg_offset
        The CoM stays within ``leg_length`` (m) of ``foot + [0, 0, leg_offset]`` for each foot held.
    min_height
        Least CoM height (m) above each foot held.
    arm_length, shoulder_offset
        The CoM + ``[0, 0, shoulder_offset]`` stays within ``arm_length`` (m) of each palm held.
    final_box
        Half sizes (m) of the box about ``last feet mid-point + [0, 0, com_height]`` holding the final CoM.
    torsion_radius
        ρ of the torsional limit ``|τ| ≤ μ ρ f_z`` as a fraction of the footprint's smaller half side.
    max_iterations, tolerance
        SCP iteration cap and relative objective improvement that stops it.
    trust_region
        Initial half size of the trust region on ``r`` (m); ``z`` and ``f`` use the same fraction of
        their ranges.
    w_rest
        With ``terminal_rest``: weight of ``‖k/M‖²`` at the last two samples in the objective, so that
        the SCP (which judges a step by the objective with ``k`` integrated exactly) only keeps steps
        whose true final angular momentum is near the zero its linearised rows ask for.
    """

    dt: float = 0.2
    friction: float = 0.5
    w_lmom: float = 0.2
    w_lmom_rate: float = 0.01
    w_amom: float = 1.0
    w_amom_rate: float = 0.3
    w_force: float = 0.01
    w_torque: float = 1.0
    w_lateral: float = 10.0
    w_cop: float = 1.0
    leg_length: float = 0.80
    leg_offset: float = 0.24
    min_height: float = 0.55
    arm_length: float = 1.10
    shoulder_offset: float = 0.45
    final_box: tuple[float, float, float] = (0.1, 0.1, 0.1)
    torsion_radius: float = 0.5
    max_iterations: int = 10
    tolerance: float = 1e-3
    trust_region: float = 0.05
    w_rest: float = 1e4


@dataclass
class DynamicsResult:
    """Outcome of one optimization.

    ``status`` is ``optimal`` (SCP converged), ``certified`` (feasible, objective not optimized:
    :meth:`CentroidalProblem.certify`), ``iteration_limit`` (feasible,
    SCP stopped at ``max_iterations`` or at the deadline), ``infeasible`` (no
    trajectory satisfies the constraints), ``time_limit`` (the deadline came
    before the first convex solve decided feasibility) or ``solver_error``. Trajectories are ``None``
    unless ``feasible``. Samples: ``com``/``lmom``/``amom`` have ``T + 1``
    rows; per-step series (``forces``, ``torques``, ``cops``, world frame, N,
    N m, m; zero when not held) and ``labels``/``in_contact`` have ``T``.
    """

    status: str
    feasible: bool
    objective: float = math.inf
    terms: dict[str, float] = field(default_factory=dict)
    com: np.ndarray | None = None
    lmom: np.ndarray | None = None
    amom: np.ndarray | None = None
    forces: dict[str, np.ndarray] = field(default_factory=dict)
    torques: dict[str, np.ndarray] = field(default_factory=dict)
    cops: dict[str, np.ndarray] = field(default_factory=dict)
    labels: list[int] = field(default_factory=list)
    in_contact: list[list[str]] = field(default_factory=list)
    iterations: int = 0
    solve_time_s: float = 0.0
    mass: float = 0.0
    dt: float = 0.2

    @property
    def final_com(self) -> np.ndarray:
        assert self.com is not None
        return self.com[-1]

    @property
    def final_com_velocity(self) -> np.ndarray:
        assert self.lmom is not None
        return self.lmom[-1] / self.mass


def _skew_batch(a: np.ndarray) -> np.ndarray:
    """Skew matrices (n×3×3) with ``S(a) b = a × b``."""
    out = np.zeros((len(a), 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -a[:, 2], a[:, 1]
    out[:, 1, 0], out[:, 1, 2] = a[:, 2], -a[:, 0]
    out[:, 2, 0], out[:, 2, 1] = -a[:, 1], a[:, 0]
    return out


def _clarabel_settings() -> "clarabel.DefaultSettings":
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False
    return settings


_SETTINGS = _clarabel_settings()


class _Coo:
    """Sparse rows ``A x + s = b`` of one cone group, built from COO triplets."""

    def __init__(self) -> None:
        self.i: list[np.ndarray] = []
        self.j: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.rhs: list[np.ndarray] = []
        self.count = 0

    def reserve(self, k: int, rhs: np.ndarray | float = 0.0) -> np.ndarray:
        """``k`` new rows (their indices), with right-hand sides ``rhs``."""
        rows = np.arange(self.count, self.count + k)
        self.count += k
        self.rhs.append(np.broadcast_to(np.asarray(rhs, dtype=float), (k,)).copy())
        return rows

    def put(self, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray) -> None:
        """Entries ``A[rows[i], cols[i, :]] = vals[i, :]`` (broadcast)."""
        rows = np.asarray(rows, dtype=np.int64).reshape(-1, 1)
        cols = np.asarray(cols, dtype=np.int64)
        cols = cols.reshape(len(rows), -1) if cols.ndim > 1 or cols.size == len(rows) else \
            np.broadcast_to(cols, (len(rows), cols.size))
        vals = np.broadcast_to(np.asarray(vals, dtype=float), cols.shape)
        self.i.append(np.broadcast_to(rows, cols.shape).reshape(-1))
        self.j.append(cols.reshape(-1))
        self.v.append(vals.reshape(-1))

    def matrix(self, n: int) -> tuple[sp.csc_matrix, np.ndarray]:
        if not self.count:
            return sp.csc_matrix((0, n)), np.zeros(0)
        i = np.concatenate(self.i) if self.i else np.zeros(0, dtype=np.int64)
        j = np.concatenate(self.j) if self.j else np.zeros(0, dtype=np.int64)
        v = np.concatenate(self.v) if self.v else np.zeros(0)
        return sp.csc_matrix((v, (i, j)), shape=(self.count, n)), np.concatenate(self.rhs)


class CentroidalProblem:
    """One fixed-timing problem: phases, initial CoM state, final CoM box, optional stop at the end."""

    def __init__(self, phases: Sequence[Phase], mass: float, initial_com: np.ndarray,
                 initial_velocity: np.ndarray, final_center: np.ndarray, stop_at_end: bool,
                 settings: OptimizerSettings | None = None, terminal_rest: bool = False,
                 initial_angular_momentum: np.ndarray | None = None) -> None:
        self.s = settings or OptimizerSettings()
        self.terminal_rest = terminal_rest
        self.h0 = np.zeros(3) if initial_angular_momentum is None else \
            np.asarray(initial_angular_momentum, dtype=float) / float(mass)
        self.mass = float(mass)
        self.steps: list[tuple[ContactSpec, ...]] = []
        self.labels: list[int] = []
        for phase in phases:
            self.steps.extend([phase.contacts] * phase.steps)
            self.labels.extend([phase.label] * phase.steps)
        self.T = len(self.steps)
        if self.T == 0:
            raise ValueError("no time steps")
        self.r0 = np.asarray(initial_com, dtype=float)
        self.v0 = np.asarray(initial_velocity, dtype=float)
        self.final_center = np.asarray(final_center, dtype=float)
        self.stop_at_end = stop_at_end
        n_samples = self.T + 1
        self.base = 9 * n_samples
        self.blocks: list[list[int]] = []          # per step: variable offset of each contact block
        offset = self.base
        for contacts in self.steps:
            self.blocks.append([offset + 6 * j for j in range(len(contacts))])
            offset += 6 * len(contacts)
        self.n = offset
        self._build_static()

    # variable offsets
    def r(self, t: int) -> int:
        return 3 * t

    def v(self, t: int) -> int:
        return 3 * (self.T + 1) + 3 * t

    def h(self, t: int) -> int:
        return 6 * (self.T + 1) + 3 * t

    def _build_static(self) -> None:
        """The constraints that do not change between SCP iterations."""
        s, T, dt = self.s, self.T, self.s.dt
        eq, ineq, soc, kin = _Coo(), _Coo(), _Coo(), _Coo()
        three = np.arange(3)
        for start, value in ((self.r(0), self.r0), (self.v(0), self.v0), (self.h(0), self.h0)):
            eq.put(eq.reserve(3, value), (start + three)[:, None], 1.0)
        # every contact held at every step ("contact-step"), vectorised
        contacts = [c for step in self.steps for c in step]
        n_cs = len(contacts)
        self.cs_step = np.array([t for t, step in enumerate(self.steps) for _ in step], dtype=np.int64)
        self.cs_off = np.array([off for offs in self.blocks for off in offs], dtype=np.int64)
        self.cs_rot = np.array([c.rotation for c in contacts], dtype=float).reshape(-1, 3, 3)
        self.cs_pos = np.array([c.position for c in contacts], dtype=float).reshape(-1, 3)
        self.cs_size = np.array([c.size for c in contacts], dtype=float).reshape(-1, 2)
        foot = np.array([c.foot for c in contacts], dtype=bool)
        mu = np.array([s.friction if c.friction is None else c.friction for c in contacts], dtype=float)
        steps = np.arange(T)
        for axis in range(3):
            # v_{t+1} − v_t − dt g Σ_e (R_e f_e)_axis = dt g_axis
            rows = eq.reserve(T, dt * _G[axis])
            eq.put(rows, (3 * (T + 1) + 3 * (steps + 1) + axis)[:, None], 1.0)
            eq.put(rows, (3 * (T + 1) + 3 * steps + axis)[:, None], -1.0)
            eq.put(rows[self.cs_step], self.cs_off[:, None] + three, -dt * GRAVITY * self.cs_rot[:, axis, :])
            # r_{t+1} − r_t − dt v_{t+1} = 0
            rows = eq.reserve(T)
            eq.put(rows, np.column_stack([3 * (steps + 1) + axis, 3 * steps + axis,
                                          3 * (T + 1) + 3 * (steps + 1) + axis]), np.array([1.0, -1.0, -dt]))
        if self.stop_at_end:
            eq.put(eq.reserve(3), (self.v(T) + three)[:, None], 1.0)
        if self.terminal_rest and T >= 2:
            eq.put(eq.reserve(3), (self.v(T - 1) + three)[:, None], 1.0)
        if n_cs:
            half = 0.5 * self.cs_size
            for k in (3, 4):                                       # |z| ≤ half size (CoP in the footprint)
                for sign in (1.0, -1.0):
                    ineq.put(ineq.reserve(n_cs, half[:, k - 3]), (self.cs_off + k)[:, None], sign)
            rho = mu * s.torsion_radius * half.min(axis=1)
            for sign in (1.0, -1.0):                               # |τ| ≤ μ ρ f_z
                rows = ineq.reserve(n_cs)
                ineq.put(rows, (self.cs_off + 5)[:, None], sign)
                ineq.put(rows, (self.cs_off + 2)[:, None], -rho[:, None])
            centre = np.where(foot[:, None], self.cs_pos + np.array([0.0, 0.0, s.leg_offset]),
                              self.cs_pos - np.array([0.0, 0.0, s.shoulder_offset]))
            radius = np.where(foot, s.leg_length, s.arm_length)
            feet = np.nonzero(foot)[0]
            for shift in (0, 1):                                   # both ends of the step
                samples = self.cs_step + shift
                rows = ineq.reserve(len(feet), -(self.cs_pos[feet, 2] + s.min_height))
                ineq.put(rows, (3 * samples[feet] + 2)[:, None], -1.0)
                rhs = np.column_stack([radius, -centre]).reshape(-1)
                rows = kin.reserve(4 * n_cs, rhs).reshape(n_cs, 4)
                for axis in range(3):
                    kin.put(rows[:, axis + 1], (3 * samples + axis)[:, None], -1.0)
            rows = soc.reserve(3 * n_cs).reshape(n_cs, 3)           # (μ f_z, f_x, f_y) ∈ SOC
            for k, (col, val) in enumerate(((2, -mu), (0, -1.0), (1, -1.0))):
                soc.put(rows[:, k], (self.cs_off + col)[:, None], np.broadcast_to(val, (n_cs,))[:, None])
        box = np.asarray(s.final_box, dtype=float)
        cols = (self.r(T) + three)[:, None]
        ineq.put(ineq.reserve(3, self.final_center + box), cols, 1.0)
        ineq.put(ineq.reserve(3, -(self.final_center - box)), cols, -1.0)
        n = self.n
        self._eq_m, self._eq_b = eq.matrix(n)
        self._in_m, self._in_b = ineq.matrix(n)
        self._soc_m, self._soc_b = soc.matrix(n)
        self._kin_m, self._kin_b = kin.matrix(n)
        self._n_soc3, self._n_kin = n_cs, 2 * n_cs
        self._P, self._q = self._objective()
        self._solvers: dict[bool, tuple[Any, np.ndarray, np.ndarray]] = {}   # by trust region: solver, pattern

    def _objective(self) -> tuple[sp.csc_matrix, np.ndarray]:
        """½ xᵀ P x with the objective divided by M² (momenta carried as l/M, k/M)."""
        s, T, dt, M = self.s, self.T, self.s.dt, self.mass
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []

        def quad(i: int, j: int, w: float) -> None:   # adds w·x_i·x_j to ½xᵀPx (symmetric, upper)
            if i == j:
                rows.append(i), cols.append(i), vals.append(2.0 * w)
            else:
                a, b = min(i, j), max(i, j)
                rows.append(a), cols.append(b), vals.append(w)

        def diff(i: int, j: int, w: float) -> None:   # w (x_i − x_j)²
            quad(i, i, w), quad(j, j, w), quad(i, j, -2.0 * w)

        for t in range(T + 1):
            for axis in range(3):
                if t >= 1:
                    quad(self.v(t) + axis, self.v(t) + axis, s.w_lmom)
                    quad(self.h(t) + axis, self.h(t) + axis, s.w_amom)
                if t < T:
                    diff(self.v(t + 1) + axis, self.v(t) + axis, s.w_lmom_rate / dt ** 2)
                    diff(self.h(t + 1) + axis, self.h(t) + axis, s.w_amom_rate / dt ** 2)
        if self.terminal_rest:      # merit of the linearised k_{T-1} = k_T = 0 rows: SCP steps that miss them fail
            for t in (T - 1, T):
                for axis in range(3):
                    quad(self.h(t) + axis, self.h(t) + axis, s.w_rest)
        scale = 1.0 / M ** 2
        for t, contacts in enumerate(self.steps):
            for c, off in zip(contacts, self.blocks[t]):
                for axis in range(3):
                    w = s.w_force + (s.w_lateral if axis < 2 else 0.0)
                    quad(off + axis, off + axis, w * scale)
                quad(off + 3, off + 3, s.w_cop / c.size[0] ** 2 * scale)
                quad(off + 4, off + 4, s.w_cop / c.size[1] ** 2 * scale)
                quad(off + 5, off + 5, s.w_torque * scale)
        P = sp.coo_matrix((vals, (rows, cols)), shape=(self.n, self.n)).tocsc()
        self._P_full = (P + sp.triu(P, k=1).T).tocsr()
        return P, np.zeros(self.n)

    # ------------------------------------------------------------------ SCP
    def _initial_guess(self) -> np.ndarray:
        x = np.zeros(self.n)
        for t in range(self.T + 1):
            a = t / self.T
            x[self.r(t):self.r(t) + 3] = (1 - a) * self.r0 + a * self.final_center
        for t, contacts in enumerate(self.steps):
            for c, off in zip(contacts, self.blocks[t]):
                x[off + 2] = 1.0 / len(contacts)
        return x

    def _angular_rows(self, x: np.ndarray) -> _Coo:
        """k-dynamics rows linearised at ``x``: a × b ≈ ā × b + a × b̄ − ā × b̄ per bilinear product."""
        T, dt, g = self.T, self.s.dt, GRAVITY
        rows = _Coo()
        r = x[:3 * (T + 1)].reshape(T + 1, 3)
        r_mid = 0.5 * (r[:-1] + r[1:])
        R, off, step = self.cs_rot, self.cs_off, self.cs_step
        f_bar = x[off[:, None] + np.arange(3)]
        z_bar = x[off[:, None] + np.arange(3, 5)]
        u_bar = np.column_stack([z_bar, np.zeros(len(off))])
        a_bar = self.cs_pos - r_mid[step]
        b_bar = np.einsum("nij,nj->ni", R, f_bar)
        S_b = _skew_batch(b_bar)
        coef_f = _skew_batch(a_bar) @ R + R @ _skew_batch(u_bar)          # on f_e
        coef_z = -(R @ _skew_batch(f_bar))[:, :, :2]                       # on z_e
        coef_tau = R[:, :, 2]                                              # on τ_e
        coef_r = np.zeros((T, 3, 3))
        np.add.at(coef_r, step, 0.5 * S_b)                                 # on r_t and on r_{t+1}
        constant = np.zeros((T, 3))
        np.add.at(constant, step, -np.einsum("nij,nj->ni", S_b, self.cs_pos) - np.cross(a_bar, b_bar)
                  - np.einsum("nij,nj->ni", R, np.cross(u_bar, f_bar)))
        steps = np.arange(T)
        three = np.arange(3)
        h0 = 6 * (T + 1)
        for axis in range(3):
            ids = rows.reserve(T, dt * g * constant[:, axis])
            rows.put(ids, (h0 + 3 * (steps + 1) + axis)[:, None], 1.0)
            rows.put(ids, (h0 + 3 * steps + axis)[:, None], -1.0)
            rows.put(ids, 3 * steps[:, None] + three, -dt * g * coef_r[:, axis, :])
            rows.put(ids, 3 * (steps[:, None] + 1) + three, -dt * g * coef_r[:, axis, :])
            rows.put(ids[step], off[:, None] + three, -dt * g * coef_f[:, axis, :])
            rows.put(ids[step], off[:, None] + np.arange(3, 5), -dt * g * coef_z[:, axis, :])
            rows.put(ids[step], (off + 5)[:, None], -dt * g * coef_tau[:, axis, None])
        if self.terminal_rest:                                             # k_{T-1} = k_T = 0 (§7.3)
            for t in (T - 1, T):
                rows.put(rows.reserve(3), (h0 + 3 * t + three)[:, None], 1.0)
        return rows

    def _integrate_angular(self, x: np.ndarray) -> np.ndarray:
        """x with h = k/M integrated exactly from the forces, CoPs and torques (from h_0 = k_0/M)."""
        x = x.copy()
        T, dt, g = self.T, self.s.dt, GRAVITY
        r = x[:3 * (T + 1)].reshape(T + 1, 3)
        r_mid = 0.5 * (r[:-1] + r[1:])
        R, off, step = self.cs_rot, self.cs_off, self.cs_step
        f = x[off[:, None] + np.arange(3)]
        z = np.column_stack([x[off + 3], x[off + 4], np.zeros(len(off))])
        p = self.cs_pos + np.einsum("nij,nj->ni", R, z)
        rate = np.cross(p - r_mid[step], np.einsum("nij,nj->ni", R, f)) + R[:, :, 2] * x[off + 5][:, None]
        per_step = np.zeros((T, 3))
        np.add.at(per_step, step, rate)
        h = self.h0 + np.vstack([np.zeros(3), np.cumsum(dt * g * per_step, axis=0)])
        x[6 * (T + 1):9 * (T + 1)] = h.reshape(-1)
        return x

    def true_objective(self, x: np.ndarray) -> float:
        """Objective / M² at ``x`` (whose ``h`` must be integrated exactly)."""
        return float(0.5 * x @ (self._P_full @ x))

    def _solve(self, angular: _Coo, x_bar: np.ndarray | None, radius: float,
               deadline: float | None = None) -> tuple[str, np.ndarray | None]:
        n = self.n
        a_ang, b_ang = angular.matrix(n)
        blocks_a = [self._eq_m, a_ang, self._in_m]
        blocks_b = [self._eq_b, b_ang, self._in_b]
        n_trust = 0
        if x_bar is not None:
            cols, scale = self._trust_columns()
            k = len(cols)
            eye = sp.csc_matrix((np.ones(k), (np.arange(k), cols)), shape=(k, n))
            blocks_a += [eye, -eye]
            blocks_b += [x_bar[cols] + radius * scale, -(x_bar[cols] - radius * scale)]
            n_trust = 2 * k
        blocks_a += [self._soc_m, self._kin_m]
        blocks_b += [self._soc_b, self._kin_b]
        A = sp.vstack(blocks_a, format="csc")
        b = np.concatenate(blocks_b)
        settings = _SETTINGS
        if deadline is not None:
            settings = _clarabel_settings()
            settings.time_limit = max(deadline - time.monotonic(), 1e-3)
        solver = self._solver(x_bar is not None, A, b, a_ang.shape[0], n_trust, settings)
        solution = solver.solve()
        status = str(solution.status)
        if status in ("Solved", "AlmostSolved"):
            return "solved", np.array(solution.x)
        if "PrimalInfeasible" in status:
            return "infeasible", None
        if "MaxTime" in status:
            return "time_limit", None
        return status, None

    def _solver(self, trust: bool, A: sp.csc_matrix, b: np.ndarray, n_angular: int, n_trust: int,
                settings: "clarabel.DefaultSettings") -> Any:
        """A clarabel solver of ``A x + s = b``: the SCP iterations keep the sparsity pattern of ``A`` (per
        ``trust``: with or without the trust-region rows), so the solver of the previous iteration with that
        pattern gets the new data (``update``: no new KKT assembly and symbolic factorisation); else a new one."""
        kept = self._solvers.get(trust)
        if kept is not None and np.array_equal(kept[1], A.indptr) and np.array_equal(kept[2], A.indices):
            kept[0].update(A=A, b=b, settings=settings)
            return kept[0]
        cones = [clarabel.ZeroConeT(self._eq_m.shape[0] + n_angular),
                 clarabel.NonnegativeConeT(self._in_m.shape[0] + n_trust)]
        cones += [clarabel.SecondOrderConeT(3)] * self._n_soc3
        cones += [clarabel.SecondOrderConeT(4)] * self._n_kin
        solver = clarabel.DefaultSolver(self._P, self._q, A, b, cones, settings)
        self._solvers[trust] = (solver, A.indptr.copy(), A.indices.copy())
        return solver

    def _trust_columns(self) -> tuple[np.ndarray, np.ndarray]:
        if not hasattr(self, "_tc"):
            cols, scale = [], []
            for t in range(1, self.T + 1):
                cols.extend(range(self.r(t), self.r(t) + 3))
                scale.extend([1.0] * 3)
            for t, contacts in enumerate(self.steps):
                for c, off in zip(contacts, self.blocks[t]):
                    cols.extend(range(off, off + 5))
                    scale.extend([10.0, 10.0, 10.0, 10.0 * c.size[0], 10.0 * c.size[1]])
            self._tc = (np.array(cols), np.array(scale))
        return self._tc

    def _unsolved(self, status: str, started: float) -> DynamicsResult:
        """The result of a first convex solve that returned no point: ``infeasible``, ``time_limit`` or
        ``solver_error`` (any other solver status), after ``time.perf_counter() - started`` seconds."""
        kind = status if status in ("infeasible", "time_limit") else "solver_error"
        return DynamicsResult(kind, False, iterations=1, solve_time_s=time.perf_counter() - started,
                              mass=self.mass, dt=self.s.dt)

    def certify(self, deadline: float | None = None) -> DynamicsResult:
        """Feasibility only: one convex solve of the constraints without the angular-momentum rows.

        Those rows only define ``k`` (module docstring), so this decides
        feasibility exactly as :meth:`solve` does, on a smaller and sparser
        problem (2–3× faster than its first solve). The trajectory, with ``k``
        integrated exactly, satisfies every constraint but its objective is not
        optimized (``k`` is not penalised during the solve): status
        ``certified``; else ``infeasible``, ``time_limit`` or ``solver_error``.
        With ``terminal_rest`` the rows ``k_{T-1} = k_T = 0`` constrain the
        forces, so a ``certified`` problem may still fail :meth:`solve`
        (an infeasible one never succeeds).
        """
        started = time.perf_counter()
        status, x = self._solve(_Coo(), None, 0.0, deadline)
        if x is None:
            return self._unsolved(status, started)
        result = self._result(self._integrate_angular(x), "certified")
        result.iterations = 1
        result.solve_time_s = time.perf_counter() - started
        return result

    def solve(self, deadline: float | None = None) -> DynamicsResult:
        """SCP: full re-linearisation steps while they lower the true objective, then trust-region steps.

        ``deadline`` (``time.monotonic()`` seconds) bounds the work: every
        convex solve gets the time left (clarabel's ``time_limit``) and no SCP
        step starts after it. Cut short after the first solve, the result is
        still feasible (``iteration_limit``); before, it is ``time_limit``
        (feasibility undecided, never reported as infeasible).
        """
        started = time.perf_counter()
        s = self.s
        status, x = self._solve(self._angular_rows(self._initial_guess()), None, 0.0, deadline)
        if x is None:
            return self._unsolved(status, started)
        x = self._integrate_angular(x)
        best = self.true_objective(x)
        radius: float | None = None          # None: full steps; else the trust-region half size
        iterations, converged = 1, False
        while iterations < s.max_iterations:
            if deadline is not None and time.monotonic() >= deadline:
                break
            iterations += 1
            status, candidate = self._solve(self._angular_rows(x), None if radius is None else x,
                                            0.0 if radius is None else radius, deadline)
            if status == "time_limit":
                break
            value = math.inf
            if candidate is not None:
                candidate = self._integrate_angular(candidate)
                value = self.true_objective(candidate)
            if value < best:
                improvement = (best - value) / max(best, 1e-12)
                x, best = candidate, value
                if improvement < s.tolerance:
                    converged = True
                    break
                if radius is not None:
                    radius *= 2.0
            else:
                radius = s.trust_region if radius is None else 0.25 * radius
                if radius < 1e-3:
                    converged = True
                    break
        if best <= 1e-12:
            converged = True
        result = self._result(x, "optimal" if converged else "iteration_limit")
        result.iterations = iterations
        result.solve_time_s = time.perf_counter() - started
        return result

    def _result(self, x: np.ndarray, status: str) -> DynamicsResult:
        M, T, s = self.mass, self.T, self.s
        W = M * GRAVITY
        com = x[:3 * (T + 1)].reshape(T + 1, 3)
        lmom = M * x[self.v(0):self.v(0) + 3 * (T + 1)].reshape(T + 1, 3)
        amom = M * x[self.h(0):self.h(0) + 3 * (T + 1)].reshape(T + 1, 3)
        names = sorted({c.end_effector for contacts in self.steps for c in contacts})
        forces = {ee: np.zeros((T, 3)) for ee in names}
        torques = {ee: np.zeros((T, 3)) for ee in names}
        cops = {ee: np.zeros((T, 3)) for ee in names}
        in_contact = []
        terms = dict.fromkeys(("lmom", "lmom_rate", "amom", "amom_rate", "force", "torque", "lateral", "cop"), 0.0)
        for t, contacts in enumerate(self.steps):
            in_contact.append([c.end_effector for c in contacts])
            for c, off in zip(contacts, self.blocks[t]):
                f, z, tau = x[off:off + 3], x[off + 3:off + 5], x[off + 5]
                forces[c.end_effector][t] = W * (c.rotation @ f)
                torques[c.end_effector][t] = W * tau * c.rotation[:, 2]
                cops[c.end_effector][t] = c.position + c.rotation @ (_E @ z)
                terms["force"] += s.w_force * float(f @ f)
                terms["lateral"] += s.w_lateral * float(f[:2] @ f[:2])
                terms["torque"] += s.w_torque * tau ** 2
                terms["cop"] += s.w_cop * ((z[0] / c.size[0]) ** 2 + (z[1] / c.size[1]) ** 2)
        terms["lmom"] = s.w_lmom * float(np.sum(lmom[1:] ** 2))
        terms["amom"] = s.w_amom * float(np.sum(amom[1:] ** 2))
        terms["lmom_rate"] = s.w_lmom_rate * float(np.sum((np.diff(lmom, axis=0) / s.dt) ** 2))
        terms["amom_rate"] = s.w_amom_rate * float(np.sum((np.diff(amom, axis=0) / s.dt) ** 2))
        return DynamicsResult(status, True, float(sum(terms.values())), terms, com, lmom, amom, forces, torques,
                              cops, list(self.labels), in_contact, mass=M, dt=s.dt)


def optimize(phases: Sequence[Phase], mass: float, initial_com: np.ndarray, initial_velocity: np.ndarray,
             final_center: np.ndarray, stop_at_end: bool = False,
             settings: OptimizerSettings | None = None, terminal_rest: bool = False) -> DynamicsResult:
    """Solve one fixed-timing centroidal problem (see the module docstring)."""
    return CentroidalProblem(phases, mass, initial_com, initial_velocity, final_center, stop_at_end,
                             settings, terminal_rest).solve()


def contact_specs(stance: "Stance", robot: "RobotModel", environment: "Environment | None" = None,
                  friction: float | None = None) -> tuple[ContactSpec, ...]:
    """The contacts of a stance for the optimizer; μ = min(``friction``, the surface's μ)."""
    out = []
    for c in stance:
        mu = friction
        if environment is not None and 0 <= c.surface < len(environment.surfaces):
            surface_mu = environment.surfaces[c.surface].friction
            mu = surface_mu if mu is None else min(mu, surface_mu)
        out.append(ContactSpec(c.end_effector, np.asarray(c.position, dtype=float), np.asarray(c.rotation),
                               tuple(robot.end_effectors[c.end_effector].size), c.end_effector in FEET, mu))
    return tuple(out)


def nominal_com(stance: "Stance", robot: "RobotModel") -> np.ndarray:
    """The CoM of a stance at rest (m): the feet mid-point raised by the robot's ``com_height`` along world Z."""
    return stance.feet_midpoint + np.array([0.0, 0.0, robot.com_height])


def dynamics_document(result: DynamicsResult) -> dict[str, Any]:
    """The SPEC §2 ``dynamics`` block of a feasible result (per-step forces, one sample more of CoM/momenta)."""
    if not result.feasible or result.com is None or result.lmom is None or result.amom is None:
        raise ValueError("only a feasible result has a dynamics block")

    def rows(a: np.ndarray) -> list[list[float]]:
        return [[float(v) for v in row] for row in a]

    return {
        "dt": float(result.dt),
        "com": rows(result.com),
        "linear_momentum": rows(result.lmom),
        "angular_momentum": rows(result.amom),
        "forces": {ee: rows(v) for ee, v in result.forces.items()},
        "torques": {ee: rows(v) for ee, v in result.torques.items()},
        "cop": {ee: rows(v) for ee, v in result.cops.items()},
        "stance": [int(s) for s in result.labels],
        "in_contact": [list(names) for names in result.in_contact],
        "objective": float(result.objective),
        "objective_terms": {k: float(v) for k, v in result.terms.items()},
    }
