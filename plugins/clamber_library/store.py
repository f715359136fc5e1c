"""The library file: one SQLite database of aligned plans (Eq. 4.1) and their cluster table (§4.4.2).

Layout (format ``clamber.library/1``):

``meta(key, value)``
    ``format``, ``robot`` (one robot per library), ``created``, and the
    cluster table's ``cluster_method`` / ``cluster_d_max`` / ``clustered_plans``
    (the table is current while ``clustered_plans`` equals the plan count).
``plans``
    Per plan: the aligned contact sequence (§4.4.1) as ``.npy`` blobs
    (``positions``, ``rotations``, ``effectors``, ``surfaces``) with its
    ``stance_contacts``, feet indices and start–goal ``length``; the 4×4
    ``T_world_aligned``; the world-frame ``stances`` (SPEC §2 JSON), ``actions``,
    the optional joint ``trajectory``; ``provenance`` JSON (environment name and
    sha256, seed, planner config, planning time, creation time).
``environments(sha256, name, document)``
    The environments the plans were made in, each stored once.
``clusters(plan_id, cluster, representative, diameter)``

The database runs in WAL mode with a busy timeout, so several data-generation
workers add plans at once; each add is one ``BEGIN IMMEDIATE`` transaction
that first reads the plans other writers committed, then applies Alg. 2's
novelty test against all of them, so a worker killed mid-write loses only its
uncommitted plan. Every committed plan's aligned arrays stay in memory (a
:class:`~clamber_library.distance.SequenceStack`) for the novelty test.
"""
from __future__ import annotations

import ast
import functools
import io
import json
import math
import os
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote
from typing import Any, Callable, Iterable, Mapping, TypeVar

import numpy as np

from clamber.errors import InputError
from clamber.formats.plan import stance_from_document
from clamber.interfaces import LibraryPlan, PlanCluster
from clamber.model.types import Action, ActionType

from clamber_library.cluster import D_MAX, D_MIN, METHODS, cluster, is_novel
from clamber_library.distance import SequenceStack, pairwise_hausdorff
from clamber_library.sequence import ContactSequence, align, stance_documents, world_sequence

FORMAT_NAME = "clamber.library"
FORMAT_VERSION = 1
FORMAT = f"{FORMAT_NAME}/{FORMAT_VERSION}"
BUSY_TIMEOUT_MS = 60_000
"""How long a writer waits for another writer's transaction (ms)."""

_TABLES = (
    "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS environments (sha256 TEXT PRIMARY KEY, name TEXT, document TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS plans (id INTEGER PRIMARY KEY AUTOINCREMENT, positions BLOB NOT NULL, "
    "rotations BLOB NOT NULL, effectors BLOB NOT NULL, surfaces BLOB NOT NULL, stance_contacts TEXT NOT NULL, "
    "start_feet TEXT NOT NULL, goal_feet TEXT NOT NULL, length REAL NOT NULL, transform BLOB NOT NULL, "
    "stances TEXT NOT NULL, actions TEXT NOT NULL, trajectory TEXT, provenance TEXT NOT NULL, "
    "environment_sha256 TEXT)",
    "CREATE TABLE IF NOT EXISTS clusters (plan_id INTEGER PRIMARY KEY REFERENCES plans(id), "
    "cluster INTEGER NOT NULL, representative INTEGER NOT NULL, diameter REAL NOT NULL)",
)
T = TypeVar("T")
_SEQUENCE_COLUMNS = "id, positions, rotations, effectors, surfaces, stance_contacts, start_feet, goal_feet, length"


def _blob(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(array), allow_pickle=False)
    return buffer.getvalue()


_NPY_MAGIC = b"\x93NUMPY"


@functools.lru_cache(maxsize=1024)
def _npy_header(header: bytes) -> tuple[np.dtype, tuple[int, ...], bool] | None:
    """dtype, shape and Fortran order of an ``.npy`` header; ``None`` for one :func:`numpy.load` must read.

    A library's arrays have few distinct headers (their shapes differ by the
    number of contacts), so each is parsed once.
    """
    try:
        fields = ast.literal_eval(header.decode("latin1"))
        dtype = np.dtype(fields["descr"])
        shape = tuple(int(n) for n in fields["shape"])
        fortran = bool(fields["fortran_order"])
    except (ValueError, TypeError, KeyError, SyntaxError):
        return None
    return None if dtype.hasobject else (dtype, shape, fortran)


def _array(blob: bytes) -> np.ndarray:
    """The array of an ``.npy`` blob (as :func:`numpy.load` reads it, the header parsed once per shape)."""
    version = blob[6] if len(blob) > 9 and blob[:6] == _NPY_MAGIC else 0
    if version in (1, 2, 3):
        width = 2 if version == 1 else 4
        size = int.from_bytes(blob[8:8 + width], "little")
        start = 8 + width
        parsed = _npy_header(bytes(blob[start:start + size]))
        if parsed is not None:
            dtype, shape, fortran = parsed
            count = math.prod(shape)
            if len(blob) - start - size == count * dtype.itemsize:
                flat = np.frombuffer(blob, dtype, count=count, offset=start + size)
                return flat.reshape(shape, order="F" if fortran else "C").copy(order="K")
    return np.load(io.BytesIO(blob), allow_pickle=False)


def _database_errors(method: Callable[..., T]) -> Callable[..., T]:
    """A SQLite error of the file (corrupt pages, a lock held past the busy timeout) as an InputError naming it."""
    @functools.wraps(method)
    def checked(self: "PlanStore", *args: Any, **kwargs: Any) -> T:
        try:
            return method(self, *args, **kwargs)
        except sqlite3.DatabaseError as exc:
            raise InputError(f"cannot use the plan library ({exc})", str(self.path)) from None

    return checked


@dataclass(frozen=True)
class PlanRecord:
    """A stored plan's actions, provenance, optional joint trajectory and ``T_world_aligned`` (4×4)."""

    actions: tuple[Action, ...]
    provenance: dict[str, Any]
    trajectory: dict[str, Any] | None
    transform: np.ndarray


class PlanStore:
    """An open library file for one robot.

    Parameters
    ----------
    path
        The SQLite file.
    robot
        The robot the caller plans for: a library of another robot is an
        :class:`InputError`. Required with ``create``.
    create
        Make the file (and its tables) when it does not exist or is empty.
    read_only
        Open the file immutable (as for a file in a read-only place): nothing
        is written, not even the cluster table; :meth:`add` is an error.

    Raises
    ------
    InputError
        Naming the file: missing, not SQLite, corrupt, not a plan library, a
        newer format, or another robot's library.
    """

    def __init__(self, path: str | Path, robot: str | None = None, create: bool = False,
                 read_only: bool = False) -> None:
        self.path = Path(path)
        if not self.path.is_file() and not (create and self.path.parent.is_dir()):
            where = "no such library file" if self.path.parent.is_dir() else f"folder {self.path.parent} does not exist"
            raise InputError(where, str(self.path))
        folder = self.path.parent if str(self.path.parent) else Path(".")
        exists = self.path.is_file()
        self.writable = not read_only and (not exists or os.access(self.path, os.W_OK)) and os.access(folder, os.W_OK)
        self.ids: list[int] = []
        self.sequences: list[ContactSequence] = []
        self.stack = SequenceStack()
        self._records: dict[int, PlanRecord] = {}
        try:
            if self.writable:
                self.connection = sqlite3.connect(self.path, timeout=BUSY_TIMEOUT_MS / 1000, isolation_level=None)
                self.connection.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
                self.connection.execute("PRAGMA journal_mode = WAL")
                self.connection.execute("PRAGMA synchronous = NORMAL")
            else:
                self.connection = sqlite3.connect(f"file:{quote(str(self.path.resolve()))}?mode=ro&immutable=1",
                                                  uri=True, isolation_level=None)
        except sqlite3.DatabaseError as exc:
            raise InputError(f"not a readable plan library ({exc})", str(self.path)) from None
        try:
            if create and self.writable:
                self._create(robot)
            self.meta = self._check_meta(robot)
            self.robot = self.meta["robot"]
            self.refresh()
        except sqlite3.DatabaseError as exc:
            self.connection.close()
            raise InputError(f"not a readable plan library ({exc})", str(self.path)) from None
        except BaseException:
            self.connection.close()
            raise

    def _create(self, robot: str | None) -> None:
        """Make the tables in an empty database (one with tables already is left to :meth:`_check_meta`)."""
        if robot is None:
            raise ValueError("a new library needs the robot's name")
        with self._transaction():
            if self.connection.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()[0]:
                return
            for statement in _TABLES:
                self.connection.execute(statement)
            for key, value in (("format", FORMAT), ("robot", robot), ("created", f"{time.time():.3f}")):
                self.connection.execute("INSERT OR IGNORE INTO meta (key, value) VALUES (?, ?)", (key, value))

    def _check_meta(self, robot: str | None) -> dict[str, str]:
        tables = {row[0] for row in self.connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not {"meta", "plans", "clusters", "environments"} <= tables:
            raise InputError("not a clamber plan library (no meta, plans, clusters and environments tables)",
                             str(self.path))
        meta = dict(self.connection.execute("SELECT key, value FROM meta").fetchall())
        name, _, version = meta.get("format", "").partition("/")
        if name != FORMAT_NAME or not version.isdigit() or "robot" not in meta:
            raise InputError(f"not a clamber plan library (format {meta.get('format')!r}, expected {FORMAT!r})",
                             str(self.path))
        if int(version) > FORMAT_VERSION:
            raise InputError(f"library format {meta['format']} is newer than this clamber reads ({FORMAT})",
                             str(self.path))
        if robot is not None and meta["robot"] != robot:
            raise InputError(f"a library of robot {meta['robot']!r}, not {robot!r}", str(self.path))
        return meta

    def _transaction(self) -> "_Transaction":
        return _Transaction(self.connection)

    @_database_errors
    def refresh(self) -> None:
        """Read the plans committed since the last read (by this or another process) into the cache."""
        last = self.ids[-1] if self.ids else 0
        rows = self.connection.execute(f"SELECT {_SEQUENCE_COLUMNS} FROM plans WHERE id > ? ORDER BY id", (last,))
        for plan_id, positions, rotations, effectors, surfaces, stance_contacts, start, goal, length in rows:
            try:
                sequence = ContactSequence(_array(positions), _array(rotations), _array(effectors),
                                           tuple(tuple(s) for s in json.loads(stance_contacts)),
                                           tuple(json.loads(start)), tuple(json.loads(goal)), float(length),
                                           _array(surfaces))
            except (ValueError, TypeError) as exc:
                raise InputError(f"plan {plan_id} is corrupt ({exc})", str(self.path)) from None
            self.ids.append(int(plan_id))
            self.sequences.append(sequence)
            self.stack.append(sequence)

    def __len__(self) -> int:
        return len(self.ids)

    def close(self) -> None:
        """Close the file; a writer folds the write-ahead log into it first (so immutable readers see every plan)."""
        if self.writable:
            self.connection.execute("PRAGMA wal_checkpoint(PASSIVE)")
        self.connection.close()

    def _require_writable(self) -> None:
        if not self.writable:
            raise InputError("the library file is read-only", str(self.path))

    @_database_errors
    def add(self, plan: LibraryPlan, d_min: float = D_MIN) -> int | None:
        """Add ``plan`` if it is novel (Alg. 2: Eq. 4.3 distance ≥ ``d_min`` to every stored plan): its id or None."""
        if plan.robot != self.robot:
            raise InputError(f"a plan of robot {plan.robot!r} for a library of {self.robot!r}", str(self.path))
        self._require_writable()
        world = world_sequence(plan.stances)
        sequence, transform = align(world)
        provenance = dict(plan.provenance)
        environment = dict(provenance.get("environment") or {})
        document = environment.pop("document", None)
        if document is not None and "sha256" not in environment:
            from clamber.formats.environment import document_sha256

            environment["sha256"] = document_sha256(document)
        provenance["environment"] = environment
        provenance.setdefault("created", time.time())
        with self._transaction():
            self.refresh()
            if not is_novel(self.stack.distances(sequence), d_min):
                return None
            if document is not None:
                self.connection.execute("INSERT OR IGNORE INTO environments (sha256, name, document) VALUES (?, ?, ?)",
                                        (environment["sha256"], environment.get("name"), json.dumps(document)))
            cursor = self.connection.execute(
                "INSERT INTO plans (positions, rotations, effectors, surfaces, stance_contacts, start_feet, goal_feet, "
                "length, transform, stances, actions, trajectory, provenance, environment_sha256) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (_blob(sequence.positions), _blob(sequence.rotations), _blob(sequence.effectors),
                 _blob(sequence.surfaces), json.dumps(sequence.stance_contacts), json.dumps(sequence.start_feet),
                 json.dumps(sequence.goal_feet), sequence.length, _blob(transform),
                 json.dumps(stance_documents(world)),
                 json.dumps([[a.end_effector, a.type.value] for a in plan.actions]),
                 None if plan.trajectory is None else json.dumps(plan.trajectory), json.dumps(provenance),
                 environment.get("sha256")))
            plan_id = int(cursor.lastrowid)  # type: ignore[arg-type]
        self.ids.append(plan_id)
        self.sequences.append(sequence)
        self.stack.append(sequence)
        return plan_id

    @_database_errors
    def plan(self, plan_id: int) -> tuple[LibraryPlan, np.ndarray]:
        """A stored plan in its own world frame, and its ``T_world_aligned``."""
        row = self.connection.execute("SELECT stances, actions, trajectory, provenance, transform FROM plans "
                                      "WHERE id = ?", (plan_id,)).fetchone()
        if row is None:
            raise KeyError(plan_id)
        stances, actions, trajectory, provenance, transform = row
        plan = LibraryPlan(tuple(stance_from_document(s) for s in json.loads(stances)),
                           tuple(Action(ee, ActionType(kind)) for ee, kind in json.loads(actions)), self.robot,
                           json.loads(provenance), None if trajectory is None else json.loads(trajectory))
        return plan, _array(transform)

    @_database_errors
    def records(self, plan_ids: Iterable[int]) -> dict[int, PlanRecord]:
        """What a retrieved plan needs besides its sequence (actions, provenance, trajectory, ``T_world_aligned``),
        read in one query and kept in memory."""
        plan_ids = [int(i) for i in plan_ids]
        wanted = [i for i in plan_ids if i not in self._records]
        for start in range(0, len(wanted), 500):
            chunk = wanted[start:start + 500]
            rows = self.connection.execute(
                f"SELECT id, actions, provenance, trajectory, transform FROM plans WHERE id IN "
                f"({', '.join('?' * len(chunk))})", chunk)
            for plan_id, actions, provenance, trajectory, transform in rows:
                self._records[int(plan_id)] = PlanRecord(
                    tuple(Action(ee, ActionType(kind)) for ee, kind in json.loads(actions)), json.loads(provenance),
                    None if trajectory is None else json.loads(trajectory), _array(transform))
        return {i: self._records[i] for i in plan_ids}

    @_database_errors
    def environment_document(self, sha256: str | None) -> dict[str, Any] | None:
        """The stored environment document of that hash, or None."""
        row = self.connection.execute("SELECT document FROM environments WHERE sha256 = ?", (sha256,)).fetchone()
        return None if row is None else json.loads(row[0])

    @_database_errors
    def clusters(self, method: str = METHODS[0], d_max: float = D_MAX, limit: int | None = None) -> list[PlanCluster]:
        """The cluster table, recomputed (and stored, when writable) if plans were added since or the method differs.

        With ``limit``, the clusters of the first ``limit`` plans only (computed, never stored).
        """
        self.refresh()
        if limit is not None and limit < len(self):
            return self._clustered(method, d_max, limit)
        current = self.connection.execute("SELECT key, value FROM meta WHERE key LIKE 'cluster%'").fetchall()
        meta = dict(current)
        if (meta.get("clustered_plans") == str(len(self)) and meta.get("cluster_method") == method
                and meta.get("cluster_d_max") == repr(float(d_max))):
            rows = self.connection.execute("SELECT plan_id, cluster, representative, diameter FROM clusters "
                                           "ORDER BY cluster, plan_id").fetchall()
            if len(rows) == len(self):
                return _grouped(rows)
        return self.recluster(method, d_max)

    @_database_errors
    def recluster(self, method: str = METHODS[0], d_max: float = D_MAX) -> list[PlanCluster]:
        """Cluster every stored plan (§4.4.2) and write the cluster table when the file is writable."""
        if method not in METHODS:
            raise InputError(f"clustering must be one of {list(METHODS)}, got {method!r}")
        if not self.writable:
            return self._clustered(method, d_max)
        with self._transaction():
            self.refresh()
            groups = self._clustered(method, d_max)
            self.connection.execute("DELETE FROM clusters")
            self.connection.executemany(
                "INSERT INTO clusters (plan_id, cluster, representative, diameter) VALUES (?, ?, ?, ?)",
                [(m, g.cluster, g.representative, g.diameter) for g in groups for m in g.members])
            for key, value in (("cluster_method", method), ("cluster_d_max", repr(float(d_max))),
                               ("clustered_plans", str(len(self)))):
                self.connection.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))
        return groups

    def _clustered(self, method: str, d_max: float, count: int | None = None) -> list[PlanCluster]:
        if count is None:
            distances = pairwise_hausdorff(self.stack, self.sequences)
        else:
            distances = pairwise_hausdorff(self.sequences[:count])
        result = cluster(distances, method, d_max)
        ids = np.array(self.ids[:len(distances)], dtype=np.int64)
        return [PlanCluster(k, int(ids[result.medoids[k]]), tuple(int(i) for i in ids[result.members(k)]),
                            float(result.diameters[k])) for k in range(len(result.medoids))]


def _grouped(rows: Iterable[tuple[int, int, int, float]]) -> list[PlanCluster]:
    groups: dict[int, list[Any]] = {}
    for plan_id, k, representative, diameter in rows:
        groups.setdefault(k, [representative, [], diameter])[1].append(int(plan_id))
    return [PlanCluster(int(k), int(r), tuple(m), float(d)) for k, (r, m, d) in sorted(groups.items())]


class _Transaction:
    """``BEGIN IMMEDIATE`` … ``COMMIT``, rolled back on any exception (the write lock is taken up front)."""

    def __init__(self, connection: sqlite3.Connection) -> None:
        self.connection = connection

    def __enter__(self) -> None:
        self.connection.execute("BEGIN IMMEDIATE")

    def __exit__(self, kind: Any, value: Any, traceback: Any) -> None:
        if kind is None:
            self.connection.execute("COMMIT")
        elif self.connection.in_transaction:
            self.connection.execute("ROLLBACK")


def build_library(documents: Iterable[Mapping[str, Any]], path: str | Path, robot: str = "talos",
                  sources: Iterable[str] | None = None, d_min: float = D_MIN, d_max: float = D_MAX,
                  method: str = METHODS[0]) -> "BuildSummary":
    """Add plan documents (SPEC §2, ``success``) to the library at ``path`` (made if missing) and cluster it."""
    from clamber_library.planfiles import plan_from_document

    store = PlanStore(path, robot=robot, create=True)
    try:
        names = iter(sources) if sources is not None else None
        read = added = 0
        for number, document in enumerate(documents):
            source = next(names) if names is not None else f"plans[{number}]"
            read += 1
            added += store.add(plan_from_document(document, source), d_min) is not None
        clusters = store.recluster(method, d_max)
        return BuildSummary(str(store.path), read, added, len(store), len(clusters))
    finally:
        store.close()


@dataclass(frozen=True)
class BuildSummary:
    """What :func:`build_library` did: plans read, novel plans added, library size and clusters."""

    path: str
    read: int
    added: int
    size: int
    clusters: int

    def __str__(self) -> str:
        return (f"{self.read} plans read, {self.added} novel added; {self.size} plans in {self.clusters} clusters "
                f"-> {self.path}")


__all__ = ["BUSY_TIMEOUT_MS", "FORMAT", "BuildSummary", "PlanRecord", "PlanStore", "build_library"]
