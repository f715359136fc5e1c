"""``plan_library=sqlite``: the :class:`~clamber.interfaces.PlanLibrary` of a SQLite library file (Ch. IV).

Adding follows Alg. 2 (novel when the Eq. 4.3 distance to every stored plan is
≥ d_min); :meth:`SqlitePlanLibrary.clusters` keeps §4.4.2's clusters (every
diameter ≤ d_max, medoid representatives) current; :meth:`candidates` asks
:func:`clamber_library.retrieval.retrieve` for the Alg. 3 order (contact
regions §4.5.1, Eqs. 4.4–4.8) and moves each stored plan by its transform
when the candidate is first read (:class:`RetrievedCandidates`).

The default file is the shipped library of the context's robot,
``clamber_library/libraries/<robot>/library.sqlite``, opened read-only (the
package's file is never written); ``plan_library.path=`` names another, which
is made (empty) when it does not exist yet, so a race (``planner=pfs_ra``) can
grow a library of its own.
"""
from __future__ import annotations

import operator
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Any, Sequence, overload

import numpy as np

from clamber.errors import InputError
from clamber.interfaces import LibraryPlan, PlanCluster, PlanLibrary, PlanningContext, RetrievedPlan
from clamber.interfaces.base import StrategyConfig
from clamber.interfaces.options import option
from clamber.model.types import Environment

from clamber_library.cluster import D_MAX, D_MIN, METHODS
from clamber_library.sequence import stances_from_sequence, transform_sequence, yaw_transform
from clamber_library.store import PlanStore


def shipped_library(robot: str) -> Path:
    """The shipped library file of ``robot`` (it may not exist: :class:`SqlitePlanLibrary` says so)."""
    return Path(str(files("clamber_library"))) / "libraries" / robot / "library.sqlite"


@dataclass
class SqliteConfig(StrategyConfig):
    """Options of ``plan_library=sqlite``.

    Attributes
    ----------
    path
        The library file; empty: the shipped library of the robot.
    d_min
        Alg. 2's novelty threshold (Eq. 4.3 distance, m).
    d_max
        §4.4.2's largest cluster diameter (m).
    clustering
        ``complete`` (complete linkage cut at d_max) or ``kmeans`` (the text's
        K = 1, 2, … schedule of k-medoids); docs/plugins/library.md compares them.
    limit
        Use only the first ``limit`` stored plans (by id) for :meth:`~SqlitePlanLibrary.candidates`,
        ``len`` and the clusters: Fig. 4.6's libraries of 20, 40, … plans out of one file. Adding
        still tests novelty against the whole file. ``null``: every plan.
    cluster_order
        How :meth:`~SqlitePlanLibrary.candidates` ranks clusters: ``best`` (by their best member's
        Ξ: the best-fitting plan comes first) or ``representative`` (by the medoid's Ξ, Alg. 3 as
        written; :func:`clamber_library.retrieval.alg3_order`).
    """

    name: str = "sqlite"
    path: str = ""
    d_min: float = option(D_MIN, ge=0)
    d_max: float = option(D_MAX, gt=0)
    clustering: str = option(METHODS[0], choices=METHODS)
    limit: int | None = option(None, ge=1)
    cluster_order: str = option("best", choices=("best", "representative"))


class SqlitePlanLibrary(PlanLibrary):
    """A plan library in one SQLite file (:class:`~clamber_library.store.PlanStore`) for the context's robot.

    The file is opened on first use (and again in a child process: a
    pickled library carries its config, not its connection).
    """

    Config = SqliteConfig

    def __init__(self, config: SqliteConfig, context: PlanningContext) -> None:
        super().__init__(config, context)
        self._store: PlanStore | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_store": None}

    @property
    def store(self) -> PlanStore:
        """The open library file."""
        if self._store is None:
            robot = self.context.robot.name
            if self.config.path:
                self._store = PlanStore(self.config.path, robot=robot, create=True)
            else:
                path = shipped_library(robot)
                if not path.is_file():
                    raise InputError(f"plan_library.path: no shipped library for robot {robot!r} at {path}; "
                                     "give plan_library.path=LIB.sqlite")
                self._store = PlanStore(path, robot=robot, read_only=True)
        return self._store

    def close(self) -> None:
        """Close the file (it is opened again on next use)."""
        if self._store is not None:
            self._store.close()
            self._store = None

    def add(self, plans: Sequence[LibraryPlan]) -> list[int | None]:
        return [self.store.add(plan, self.config.d_min) for plan in plans]

    def __len__(self) -> int:
        self.store.refresh()
        return len(self.store) if self.config.limit is None else min(len(self.store), self.config.limit)

    def clusters(self) -> list[PlanCluster]:
        return self.store.clusters(self.config.clustering, self.config.d_max, self.config.limit)

    def candidates(self, environment: Environment) -> "RetrievedCandidates":
        """Alg. 3's candidates: :func:`~clamber_library.retrieval.retrieve` on the stored aligned sequences.

        ``retrieve`` gets the sequences in store order and the clusters with
        members and representatives as indices into that list; it returns
        ``(index, cluster, Ξ, (x, y, z, θ))`` in Alg. 3 order. The candidates
        come back as a :class:`RetrievedCandidates` sequence in that order,
        whose plans are built when first read (RA reads them in order and
        stops at the first that passes).
        """
        from clamber_library.retrieval import retrieve

        store = self.store
        groups = self.clusters()
        position = {plan_id: index for index, plan_id in enumerate(store.ids)}
        by_index = [PlanCluster(g.cluster, position[g.representative], tuple(position[m] for m in g.members),
                                g.diameter) for g in groups]
        sequences = store.sequences[:sum(len(g.members) for g in groups)]  # the plans the clusters cover
        return RetrievedCandidates(store, retrieve(environment, self.context.robot, sequences, by_index,
                                                   self.config.cluster_order))


class RetrievedCandidates(SequenceABC):
    """Alg. 3's candidates of one environment, in order; each :class:`RetrievedPlan` is built when first read.

    Each candidate's plan is the stored plan moved by ``T_new = transform ∘
    aligned``; its contacts' surfaces are −1 (the adaptation assigns them)
    and its provenance gains ``retrieved`` (the library id and the 4×4 world
    motion from the stored plan's frame, for moving its joint trajectory).
    The records the plans need are read from the store up to :data:`BATCH` at a time: the candidate read
    and the unbuilt ones of its cluster that follow it (RA visits the clusters in turn).

    Parameters
    ----------
    store
        The open library file the candidates come from.
    ordered
        :func:`~clamber_library.retrieval.retrieve`'s ``(index, cluster, Ξ, (x, y, z, θ))`` in Alg. 3 order.
    """

    BATCH = 8

    def __init__(self, store: PlanStore, ordered: Sequence[tuple[int, int, float, tuple[float, ...]]]) -> None:
        self._store = store
        self._ordered = list(ordered)
        self._built: dict[int, RetrievedPlan] = {}

    def __len__(self) -> int:
        return len(self._ordered)

    @property
    def plan_ids(self) -> list[int]:
        """The library ids of the candidates, in order (no plan is built)."""
        return [self._store.ids[index] for index, *_ in self._ordered]

    @property
    def cluster_ids(self) -> list[int]:
        """The cluster of each candidate, in order (no plan is built)."""
        return [int(cluster) for _, cluster, *_ in self._ordered]

    @overload
    def __getitem__(self, item: int) -> RetrievedPlan: ...

    @overload
    def __getitem__(self, item: slice) -> list[RetrievedPlan]: ...

    def __getitem__(self, item: int | slice) -> RetrievedPlan | list[RetrievedPlan]:
        if isinstance(item, slice):
            return [self[k] for k in range(*item.indices(len(self)))]
        k = operator.index(item)
        if k < 0:
            k += len(self)
        if not 0 <= k < len(self):
            raise IndexError(f"candidate {item} of {len(self)}")
        if k not in self._built:
            cluster = self._ordered[k][1]
            self._build([j for j in range(k, min(k + self.BATCH, len(self)))
                         if j not in self._built and self._ordered[j][1] == cluster])
        return self._built[k]

    def _build(self, positions: list[int]) -> None:
        """Build the candidates at ``positions`` (of the order), reading their records in one query."""
        store = self._store
        records = store.records(store.ids[self._ordered[k][0]] for k in positions)
        for k in positions:
            index, cluster_id, score, transform = self._ordered[k]
            plan_id = store.ids[index]
            record = records[plan_id]
            sequence = store.sequences[index]
            stances = stances_from_sequence(transform_sequence(sequence, *transform),
                                            surfaces=np.full(len(sequence), -1))
            motion = yaw_transform(*transform) @ np.linalg.inv(record.transform)
            provenance = {**record.provenance, "retrieved": {"plan_id": plan_id, "motion": motion.tolist()}}
            plan = LibraryPlan(tuple(stances), record.actions, store.robot, provenance, record.trajectory)
            self._built[k] = RetrievedPlan(plan_id, int(cluster_id), float(score),
                                           tuple(float(v) for v in transform), plan)  # type: ignore[arg-type]


__all__ = ["RetrievedCandidates", "SqliteConfig", "SqlitePlanLibrary", "shipped_library"]
