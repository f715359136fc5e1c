"""Plan files (SPEC §2): building the document from a planner outcome and writing it atomically."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import IO, Any, Callable, Mapping

from clamber.interfaces import PlanOutcome
from clamber.model.robot import RobotModel
from clamber.model.extensions import STANCE_FIELDS_RESERVED
from clamber.model.types import Contact, Environment, Stance, State

PLAN_FORMAT = "clamber.plan/1"


def stance_document(stance: Stance) -> dict[str, Any]:
    return {"contacts": {c.end_effector: {"position": [float(v) for v in c.position],
                                          "quaternion": [float(v) for v in c.quaternion],
                                          "surface": int(c.surface)} for c in stance}}


def stance_from_document(entry: Mapping[str, Any]) -> Stance:
    """The :class:`Stance` of a plan file's ``stances[i]`` (the inverse of :func:`stance_document`; unchecked)."""
    return Stance({ee: Contact.from_quaternion(ee, c["position"], c["quaternion"], int(c["surface"]))
                   for ee, c in entry["contacts"].items()})


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def outcome_states(outcome: PlanOutcome) -> list[State]:
    """The search states of a plan, first to last (from its steps; ``[]`` for a plan without steps)."""
    if not outcome.steps:
        return []
    return [outcome.steps[0].transition.parent] + [step.transition.child for step in outcome.steps]


def write_extensions(document: dict[str, Any], states: list[State]) -> None:
    """Write the documented state extensions of a plan's states into its SPEC §2 document.

    Each value's ``stance_fields`` become fields of its stance's entry; each
    extension with a ``plan_block`` present on any state becomes the top-level
    block named after it, from the values of all states (``None`` where absent).

    Raises
    ------
    ValueError
        Two extensions write the same field, an extension writes ``contacts``
        or a key the document already has, or the states do not match the stances.
    """
    stances = document["stances"]
    if len(states) != len(stances):
        raise ValueError(f"{len(states)} states for {len(stances)} stances")
    owners: dict[tuple[int, str], str] = {}
    blocks: dict[str, Any] = {}
    for index, (state, entry) in enumerate(zip(states, stances)):
        for extension, value in state.values.items():
            if extension.plan_block is not None:
                blocks.setdefault(extension.name, extension)
            if extension.stance_fields is None:
                continue
            for name, field_value in extension.stance_fields(value).items():
                other = owners.setdefault((index, name), extension.name)
                if name in STANCE_FIELDS_RESERVED or other != extension.name:
                    owner = "the stance itself" if name in STANCE_FIELDS_RESERVED else f"extension {other!r}"
                    raise ValueError(f"state extension {extension.name!r} writes stances[{index}].{name}, "
                                     f"which {owner} writes")
                entry[name] = field_value
    for name, extension in blocks.items():
        if name in document:
            raise ValueError(f"state extension {name!r} would overwrite the plan's {name!r} block")
        document[name] = extension.plan_block([state.get(extension) for state in states])


def plan_document(outcome: PlanOutcome, environment: Environment, robot: RobotModel,
                  config: dict[str, Any]) -> dict[str, Any]:
    """The SPEC §2 document of a planner outcome, with the documented extensions of its states."""
    transitions = []
    for step in outcome.steps:
        terms = {k: float(v) for k, v in step.cost_terms.items()}
        transitions.append({"end_effector": step.transition.action.end_effector,
                            "type": step.transition.action.type.value,
                            "cost": {"total": float(sum(terms.values())), "terms": terms}})
    document: dict[str, Any] = {
        "format": PLAN_FORMAT,
        "status": outcome.status,
        "message": outcome.message,
        "robot": robot.to_document(),
        "environment": {"name": environment.name, "sha256": environment.sha256,
                        "document": environment.document},
        "balance": outcome.balance,
        "config": config,
        "stances": [stance_document(s) for s in outcome.stances],
        "transitions": transitions,
        "solutions": [{"time_s": float(s["time_s"]), "cost": _finite(s["cost"])} for s in outcome.solutions],
        "stats": outcome.stats,
    }
    document.update(outcome.extra)
    states = outcome_states(outcome)
    if states:
        write_extensions(document, states)
    return document


def write_atomic(path: str | Path, write: Callable[[IO[Any]], Any], binary: bool = False) -> Path:
    """Write through a temporary file in the same folder (never half-written), mode as the umask allows."""
    path = Path(path)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or Path("."))
    try:
        with os.fdopen(handle, "wb" if binary else "w") as stream:
            write(stream)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def write_json_atomic(document: dict[str, Any], path: str | Path) -> Path:
    """Write a JSON document atomically (see :func:`write_atomic`)."""
    return write_atomic(path, lambda stream: stream.write(json.dumps(document, indent=1) + "\n"))


def check_writable(path: str | Path, what: str) -> Path:
    """Fail early (before planning) when an output path cannot be written."""
    from clamber.errors import InputError

    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{what}={path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise InputError(f"{what}={path}: not writable")
    return path
