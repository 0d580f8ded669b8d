"""The pipeline's stages by name: which ones run (Stages), what each one cost (StageReport),
and the method labels that name both the search algorithm and the stages around it."""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..errors import UserError
from ..optimize import parse_label
from ..optimize.registry import Method

#: Stages a label can add to its search algorithm, in pipeline order.
STAGE_NAMES = ("seed", "band", "polish")
#: The algorithm a label without one names (it then runs no search of its own).
NO_SEARCH_ALGORITHM = "cpfiba"


@dataclass(frozen=True)
class Stages:
    """Which optional stages run around the search (smoothing and the flown path always do,
    unless smooth=False)."""

    seed: bool = False
    band: bool = False
    polish: bool = False
    search: bool = True  # False: the seeds are the candidates; no optimizer runs

    @classmethod
    def default(cls) -> Stages:
        """What `uavplan plan` runs unless told otherwise: the combination bench/ablation.py
        shows best (docs/algorithms.md, "What carries the result"): seed, search, polish; the
        band stage adds nothing in 2D and harms jacksboro, so it is off."""
        return cls(seed=True, band=False, polish=True)

    def without(self, *names: str) -> Stages:
        """A copy with these stages off."""
        return replace(self, **{name: False for name in names})

    @property
    def suffix(self) -> str:
        """The label suffix, e.g. "+seed+polish" ("" for none)."""
        return "".join(f"+{name}" for name in STAGE_NAMES if getattr(self, name))


@dataclass(frozen=True)
class PlanMethod:
    """A parsed label: the search algorithm (and variant) and the stages around it."""

    search: Method
    stages: Stages

    @property
    def label(self) -> str:
        """The canonical label, e.g. "cpfiba+seed+polish", "cpfiba:paper", or "seed+polish"
        for a plan without a search."""
        if not self.stages.search:
            return self.stages.suffix[1:]
        return self.search.label + self.stages.suffix


def parse_method(label: str, stages: Stages | None = None) -> PlanMethod:
    """``ALGO[:VARIANT][+stage…]`` → the method; ``stages`` replaces the label's stages. A
    label of stages alone (``seed+polish``) runs no search."""
    name, *extra = str(label).strip().split("+")
    searching = name.strip().lower() not in STAGE_NAMES
    if not searching:
        name, extra = NO_SEARCH_ALGORITHM, [name, *extra]
    unknown = [s for s in extra if s.strip().lower() not in STAGE_NAMES]
    if unknown:
        raise UserError(f"{label!r}: unknown stage(s) {', '.join(unknown)}; stages are"
                        f" {', '.join(STAGE_NAMES)} (e.g. cpfiba+seed+polish)")
    chosen = {s.strip().lower() for s in extra}
    if len(chosen) != len(extra):
        raise UserError(f"{label!r}: a stage is named twice")
    if stages is None:
        stages = Stages(**{s: s in chosen for s in STAGE_NAMES}, search=searching)
    if not stages.search and not stages.seed:
        raise UserError(f"{label!r}: a plan without a search needs the seed stage")
    return PlanMethod(parse_label(name), stages)


@dataclass(frozen=True)
class StageReport:
    """What one stage did and cost: evaluations of the objective it made (counted like the
    search's), potential-field steps, and the CPU time, which also covers work no counter sees;
    ``equivalent`` expresses that time in evaluations at the search's cost per evaluation."""

    name: str
    evaluations: int = 0
    field_steps: int = 0
    cpu_s: float = 0.0
    note: str = ""
    equivalent: float | None = None

    def to_dict(self) -> dict[str, object]:
        """The JSON layout in plan.json (`stages`)."""
        return {"name": self.name, "evaluations": self.evaluations,
                "field_steps": self.field_steps, "cpu_s": self.cpu_s,
                "evaluations_equivalent": self.equivalent, "note": self.note}
