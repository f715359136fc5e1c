"""``bench.variants``: one benchmark run of several planner set-ups side by side (Table 5.1 of Ch. V).

An experiment's ``bench`` block may list *variants*, each a named set of plan
overrides applied on top of the command's, with the dissertation's numbers
per scene to print beside the measured ones::

    bench:
      scenes: [two_corridor, two_staircase]
      seeds: 20
      variants:
        - name: pfs_only
          overrides: []
          reference: {two_corridor: {success: 17, runs: 50, pfs: 1, ra: 0, total: 1, time_s: 138.10}}
        - name: framework_mean
          overrides: [planner=segmented, segmenter=eq59, segmenter.decision=mean]

``clamber bench experiment=X`` then runs every (variant, scene, seed);
``bench.select=[a,b]`` (or one name) runs only those, in that order — a plan
override, so that ``clamber bench -m`` can sweep it (one job per variant). Each run record gains
``variant`` and ``segments`` (counted from the plan's ``guiding_path`` block,
:mod:`clamber.formats.guiding_path`: ``pfs`` the segments PFS planned, RA's
fallbacks included, ``ra`` those RA planned, ``total`` both, ``bridges`` the
PFS bridges between RA segments (not counted in ``total``, as Table 5.1's
totals are the segmentation's); a plan without the block is one PFS segment).
The table (results.md, and stdout at the end) gives per scene and variant the
successes, the mean segment counts and the mean time to the first valid plan
of the successful runs (the planning clock: guiding path, segmentation and
every segment's search) — Table 5.1's columns — beside the reference.
"""
from __future__ import annotations

import re
import statistics
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from clamber.errors import InputError

__all__ = ["Reference", "Variant", "parse_variants", "segment_counts", "variant_rows", "variant_markdown"]

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*")
_REFERENCE_KEYS = {"success": int, "runs": int, "pfs": float, "ra": float, "total": float, "time_s": float}
#: plan keys a variant may not set: the benchmark sets them for each run
_FIXED = ("env", "seed", "out", "plot", "progress", "experiment")


@dataclass(frozen=True)
class Reference:
    """The dissertation's row for one (variant, scene): successes of ``runs``, mean segments and time (s)."""

    success: int | None = None
    runs: int | None = None
    pfs: float | None = None
    ra: float | None = None
    total: float | None = None
    time_s: float | None = None


@dataclass(frozen=True)
class Variant:
    """A named set of plan overrides, with the reference numbers per scene."""

    name: str
    overrides: tuple[str, ...] = ()
    reference: Mapping[str, Reference] = field(default_factory=dict)


def _reference(raw: Any, where: str) -> Reference:
    if not isinstance(raw, Mapping):
        raise InputError(f"{where} must be a mapping of {', '.join(_REFERENCE_KEYS)}, got {raw!r}")
    values: dict[str, Any] = {}
    for key, value in raw.items():
        kind = _REFERENCE_KEYS.get(key)
        if kind is None:
            raise InputError(f"{where}.{key}: unknown key; expected {', '.join(_REFERENCE_KEYS)}")
        ok = isinstance(value, int) if kind is int else isinstance(value, (int, float))
        if value is not None and (isinstance(value, bool) or not ok or value < 0):
            raise InputError(f"{where}.{key} must be a non-negative {kind.__name__}, got {value!r}")
        values[key] = None if value is None else kind(value)
    return Reference(**values)


def parse_variants(raw: Any, select: Any = None) -> list[Variant]:
    """The checked ``bench.variants`` list (``[]`` when none), restricted to the names in ``select``."""
    from clamber.app.arguments import override_key, parse_overrides

    if raw is None:
        if select is not None:
            raise InputError("bench.select: the experiment's bench block lists no variants to choose from")
        return []
    if not isinstance(raw, list) or not raw:
        raise InputError(f"bench.variants must be a non-empty list of {{name, overrides, reference}}, got {raw!r}")
    variants: list[Variant] = []
    for i, entry in enumerate(raw):
        where = f"bench.variants[{i}]"
        if not isinstance(entry, Mapping):
            raise InputError(f"{where} must be a mapping with name and overrides, got {entry!r}")
        unknown = set(entry) - {"name", "overrides", "reference"}
        if unknown:
            raise InputError(f"{where}.{sorted(unknown)[0]}: unknown key; expected name, overrides, reference")
        name = entry.get("name")
        if not isinstance(name, str) or not _NAME.fullmatch(name):
            raise InputError(f"{where}.name must be a word (letters, digits, _ or -), got {name!r}")
        if any(v.name == name for v in variants):
            raise InputError(f"{where}.name: {name!r} names two variants")
        overrides = entry.get("overrides") or []
        if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
            raise InputError(f"{where}.overrides must be a list of key=value strings, got {overrides!r}")
        parse_overrides(overrides, f"{where}.overrides")
        for o in overrides:
            if override_key(o).lstrip("~+") in _FIXED:
                raise InputError(f"{where}.overrides: {o!r} sets a key the benchmark sets for each run")
        references = entry.get("reference") or {}
        if not isinstance(references, Mapping):
            raise InputError(f"{where}.reference must map scene names to numbers, got {references!r}")
        variants.append(Variant(name, tuple(overrides),
                                {str(scene): _reference(ref, f"{where}.reference.{scene}")
                                 for scene, ref in references.items()}))
    if select is None:
        return variants
    names = [select] if isinstance(select, str) else select
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise InputError(f"bench.select must be a variant name or a list of names, got {select!r}")
    known = {v.name: v for v in variants}
    for n in names:
        if n not in known:
            raise InputError(f"bench.select: unknown variant {n!r}; the experiment has {', '.join(known)}")
    return [known[n] for n in dict.fromkeys(names)]


def segment_counts(document: Mapping[str, Any]) -> dict[str, int]:
    """Segments of a plan by planner (module docstring); a plan without a guiding path is one PFS segment."""
    from clamber.formats.guiding_path import read_guiding_path

    block = read_guiding_path(document)
    if block is None:
        return {"pfs": 1, "ra": 0, "total": 1, "bridges": 0, "fallbacks": 0}
    planned = [s for s in block.segments if s.planned_by != "pfs_bridge"]
    pfs = sum(1 for s in planned if s.planned_by != "ra")
    ra = len(planned) - pfs
    return {"pfs": pfs, "ra": ra, "total": pfs + ra, "bridges": len(block.segments) - len(planned),
            "fallbacks": sum(1 for s in planned if s.planned_by == "pfs_fallback")}


def _mean(values: Sequence[float]) -> float | None:
    return float(statistics.fmean(values)) if values else None


def variant_rows(records: Sequence[dict[str, Any]], variants: Sequence[Variant],
                 scenes: Sequence[str]) -> list[dict[str, Any]]:
    """One row per (scene, variant) that ran: successes, mean segments and time to the first plan of the successes."""
    rows = []
    for scene in scenes:
        for variant in variants:
            runs = [r for r in records if r["scene"] == scene and r.get("variant") == variant.name]
            if not runs:
                continue
            solved = [r for r in runs if r["success"]]
            counted = [r["segments"] for r in solved if r.get("segments")]
            reference = variant.reference.get(scene, Reference())
            rows.append({
                "scene": scene, "variant": variant.name, "successes": len(solved), "runs": len(runs),
                "pfs": _mean([c["pfs"] for c in counted]), "ra": _mean([c["ra"] for c in counted]),
                "total": _mean([c["total"] for c in counted]),
                "time_s": _mean([r["time_to_first_s"] for r in solved if r["time_to_first_s"] is not None]),
                "reference": reference.__dict__,
            })
    return rows


def _num(value: float | None, fmt: str = ".2f") -> str:
    return "–" if value is None else format(value, fmt)


def _segments(pfs: float | None, ra: float | None, total: float | None) -> str:
    return "–" if total is None else f"{_num(pfs)}/{_num(ra)}/{_num(total)}"


def variant_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Table 5.1's columns, measured beside the reference (empty when no variant ran)."""
    if not rows:
        return ""
    lines = ["| scene | variant | success | segments PFS/RA/total | time (s) | reference success "
             "| reference segments | reference time (s) |", "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        ref = row["reference"]
        ref_success = "–" if ref["success"] is None else f"{ref['success']}/{_num(ref['runs'], 'd')}"
        lines.append(f"| {row['scene']} | {row['variant']} | {row['successes']}/{row['runs']} "
                     f"| {_segments(row['pfs'], row['ra'], row['total'])} | {_num(row['time_s'])} "
                     f"| {ref_success} | {_segments(ref['pfs'], ref['ra'], ref['total'])} "
                     f"| {_num(ref['time_s'])} |")
    return "\n".join(lines) + "\n"
