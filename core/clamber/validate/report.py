"""What ``clamber validate`` found: one :class:`Violation` per broken rule, collected in a :class:`ValidationReport`."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Violation:
    """One broken rule: where (stance / transition index, end effector), which check, and why."""

    stance: int | None
    transition: int | None
    end_effector: str | None
    check: str
    message: str

    def location(self) -> str:
        parts = []
        if self.stance is not None:
            parts.append(f"stance {self.stance}")
        if self.transition is not None:
            parts.append(f"transition {self.transition}")
        if self.end_effector is not None:
            parts.append(self.end_effector)
        return ", ".join(parts) if parts else "plan"

    def __str__(self) -> str:
        return f"{self.location()}: {self.message}"


@dataclass
class ValidationReport:
    """All violations found, and how many individual checks of each kind ran."""

    violations: list[Violation] = field(default_factory=list)
    checked: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.violations

    @property
    def failed_checks(self) -> set[str]:
        """The ``check`` names that have at least one violation."""
        return {v.check for v in self.violations}

    def summary(self) -> str:
        """One line per violation (``stance 3, left_foot: contact 0.100 m off surface 0 …``); '' when ok."""
        return "\n".join(str(v) for v in self.violations)

    def count(self, check: str, n: int = 1) -> None:
        """Record that ``n`` checks of kind ``check`` ran."""
        self.checked[check] = self.checked.get(check, 0) + n

    def add(self, check: str, message: str, *, stance: int | None = None, transition: int | None = None,
            end_effector: str | None = None) -> None:
        """Record a violation."""
        self.violations.append(Violation(stance, transition, end_effector, check, message))


__all__ = ["ValidationReport", "Violation"]
