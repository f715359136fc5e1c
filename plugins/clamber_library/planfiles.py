"""Plan files (SPEC §2) in and out of a library: a :class:`LibraryPlan` from a plan document and back.

A plan file's stances, transitions, robot name, optional ``trajectory`` and
provenance (environment name, sha256 and document; the config's seed; the
planner config; the planning time; the transition costs) become a
:class:`LibraryPlan`; exporting
writes a plan document that embeds its environment again, so ``clamber
validate`` reads it like the planner's own output.
"""
from __future__ import annotations

import time
from typing import Any, Mapping

from clamber.errors import InputError
from clamber.formats.plan import PLAN_FORMAT, stance_document
from clamber.formats.plan_reader import check_plan_structure, plan_stances
from clamber.interfaces import LibraryPlan
from clamber.model.types import Action, ActionType, END_EFFECTORS, Stance

PLANNER_KEYS = ("planner", "search", "heuristic", "edge_cost", "transition", "feasibility", "time_limit")
"""The config keys a plan's provenance keeps (the rest of the resolved config is the command's business)."""


def plan_from_document(document: Mapping[str, Any], source: str = "plan") -> LibraryPlan:
    """The :class:`LibraryPlan` of a ``success`` SPEC §2 document.

    Raises
    ------
    InputError
        Not an interpretable plan, not a ``success``, an unknown end effector
        or action type, or stances and transitions that do not match.
    """
    check_plan_structure(document, source)
    if document["status"] != "success":
        raise InputError(f"status is {document['status']!r}: only a 'success' plan goes into a library", source)
    raw = plan_stances(document, source)
    for index, contacts in enumerate(raw):
        unknown = sorted(set(contacts) - set(END_EFFECTORS))
        if unknown or "left_foot" not in contacts or "right_foot" not in contacts:
            raise InputError(f"stances[{index}] must hold both feet and only {list(END_EFFECTORS)}", source)
    transitions = document.get("transitions", [])
    if not raw or len(transitions) != len(raw) - 1:
        raise InputError(f"{len(raw)} stances need {max(len(raw) - 1, 0)} transitions, got {len(transitions)}",
                         source)
    try:
        actions = tuple(Action(t["end_effector"], ActionType(t["type"])) for t in transitions)
    except ValueError as exc:
        raise InputError(f"transitions: {exc}", source) from None
    config = document.get("config") or {}
    environment = document.get("environment") or {}
    solutions = document.get("solutions") or []
    stats = document.get("stats") or {}
    provenance = {
        "environment": {key: environment[key] for key in ("name", "sha256", "document") if key in environment},
        "seed": config.get("seed"),
        "config": {key: config[key] for key in PLANNER_KEYS if key in config},
        "planning_time_s": stats.get("planning_time_s", solutions[0]["time_s"] if solutions else None),
        "created": time.time(),
    }
    if all("cost" in t for t in transitions):
        provenance["costs"] = [t["cost"] for t in transitions]
    return LibraryPlan(tuple(Stance(contacts) for contacts in raw), actions, str(document["robot"]["name"]),
                       provenance, document.get("trajectory"))


def plan_to_document(plan: LibraryPlan, robot_document: Mapping[str, Any],
                     environment_document: Mapping[str, Any] | None, message: str = "") -> dict[str, Any]:
    """A SPEC §2 ``success`` document of a stored plan (its environment embedded when the library has it)."""
    provenance = dict(plan.provenance)
    environment = {key: value for key, value in dict(provenance.get("environment") or {}).items()
                   if key in ("name", "sha256")}
    if environment_document is not None:
        environment["document"] = dict(environment_document)
    document: dict[str, Any] = {
        "format": PLAN_FORMAT,
        "status": "success",
        "message": message,
        "robot": dict(robot_document),
        "environment": environment,
        "balance": "quasi-static",
        "config": {**dict(provenance.get("config") or {}), "seed": provenance.get("seed")},
        "stances": [stance_document(stance) for stance in plan.stances],
        "transitions": [{"end_effector": a.end_effector, "type": a.type.value} for a in plan.actions],
        "solutions": [],
        "stats": {} if provenance.get("planning_time_s") is None else
        {"planning_time_s": provenance["planning_time_s"]},
    }
    costs = provenance.get("costs")
    if isinstance(costs, list) and len(costs) == len(plan.actions):
        for transition, cost in zip(document["transitions"], costs):
            transition["cost"] = cost
    if plan.trajectory is not None:
        document["trajectory"] = dict(plan.trajectory)
    return document


__all__ = ["PLANNER_KEYS", "plan_from_document", "plan_to_document"]
