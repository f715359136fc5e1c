"""A library of contact plans that retrieves candidates for a new environment (Ch. IV §4.4–4.5)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from clamber.interfaces.base import Strategy
from clamber.model.types import Action, Environment, Stance


@dataclass(frozen=True)
class LibraryPlan:
    """A stored plan (Eq. 4.1): its contact sequence as stances and actions, robot and provenance.

    Attributes
    ----------
    stances
        The plan's stances, first to last (SPEC §2), world frame of the
        environment it was planned in; the library aligns them itself (§4.4.1).
    actions
        ``actions[k]`` leads from ``stances[k]`` to ``stances[k + 1]``.
    robot
        Name of the robot the plan is for (a library holds one robot's plans).
    provenance
        Where the plan came from: environment name and sha256, seed, planner
        config, planning time (s) — JSON values.
    trajectory
        The optional SPEC §2 ``trajectory`` block (joint trajectory).
    """

    stances: tuple[Stance, ...]
    actions: tuple[Action, ...]
    robot: str
    provenance: Mapping[str, Any] = field(default_factory=dict)
    trajectory: Mapping[str, Any] | None = None


@dataclass(frozen=True)
class RetrievedPlan:
    """A candidate for an environment: a stored plan moved rigidly onto the environment's contact regions.

    Attributes
    ----------
    plan_id
        The library's id of the stored plan.
    cluster
        Id of the cluster it belongs to (:meth:`PlanLibrary.clusters`).
    score
        Ξ of Eq. 4.8: the mean pose-to-region distance ξ (Eq. 4.4) of its
        contacts after alignment (m; orientation terms weighted by w_r = 0.5 m).
    transform
        The 4-DOF rigid motion ``(x, y, z, θ)`` (m, m, m, rad) of Eqs. 4.5–4.7
        that places the aligned plan in the environment.
    plan
        The plan with every stance moved by ``transform`` (its contacts not yet
        adapted into their regions).
    """

    plan_id: int
    cluster: int
    score: float
    transform: tuple[float, float, float, float]
    plan: LibraryPlan


@dataclass(frozen=True)
class PlanCluster:
    """A cluster of §4.4.2: its medoid, its members and its diameter (Eq. 4.3, ≤ d_max = 0.5)."""

    cluster: int
    representative: int
    members: tuple[int, ...]
    diameter: float


class PlanLibrary(Strategy, ABC):
    """A store of plans for one robot: add (Alg. 2), retrieve in Alg. 3 order, size, clusters.

    Unlike the models, a library is a store, so it has four narrow abstract
    methods rather than one. Distances are the symmetric Hausdorff distance
    (Eq. 4.3) under the contact distance η of Eq. 4.2 (∞ across different end
    effectors) between plans aligned as in §4.4.1.

    Contract (checked by a plan library's contract test): a plan whose distance
    to every stored plan is < d_min is not added; :meth:`candidates` returns
    plans ordered by cluster (clusters by their representative's Ξ) then by
    their own Ξ; a plan moved rigidly (x, y, z, yaw) into a moved copy of its
    own environment comes first with Ξ ≈ 0; sizes and clusters agree
    (``sum(len(c.members)) == len(library)``).
    """

    @abstractmethod
    def add(self, plans: Sequence[LibraryPlan]) -> list[int | None]:
        """Add each novel plan (Alg. 2, distance ≥ d_min = 0.1 to every stored one): its id, or ``None``."""

    @abstractmethod
    def candidates(self, environment: Environment) -> Sequence[RetrievedPlan]:
        """The stored plans that fit ``environment``, in the order of Alg. 3 (plans with an unmatched contact left out).

        A sequence (a list, or one that builds each plan when first read)."""

    @abstractmethod
    def __len__(self) -> int:
        """The number of stored plans."""

    @abstractmethod
    def clusters(self) -> list[PlanCluster]:
        """The current clustering (§4.4.2): every member in exactly one cluster."""
