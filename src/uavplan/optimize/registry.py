"""The one registry of optimizers and their variants: CLI choices, compare labels, the peers
harness and the docs all read it.

A label names a run's method: ``ALGO`` (its default variant) or ``ALGO:VARIANT``; names are
case-insensitive everywhere. Third-party optimizers register with :func:`register`, or through
the ``uavplan.algorithms`` entry-point group (loaded on first use), whose objects are
:class:`Algorithm` specs or Optimizer subclasses.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from types import MappingProxyType
from typing import Any

from uavplan.optimize.ba import BA
from uavplan.optimize.base import DEFAULT_POPULATION, Optimizer
from uavplan.optimize.cpfiba import CPFIBA, IMPROVED_VARIANT, PAPER_VARIANT
from uavplan.optimize.deba import DEBA
from uavplan.optimize.params import ParameterError

#: Entry-point group through which installed packages add algorithms.
ENTRY_POINT_GROUP = "uavplan.algorithms"


@dataclass(frozen=True)
class Variant:
    """A named design of an algorithm: parameters over the class defaults, and the potential
    field mode the problem must use for it ("band" or "paper")."""

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)
    guidance: str = "band"
    doc: str = ""


@dataclass(frozen=True)
class Algorithm:
    """A registered optimizer: its class, its variants (the first is the default) and a line
    that says what it is."""

    name: str
    cls: type[Optimizer]
    doc: str
    variants: tuple[Variant, ...] = (Variant("default"),)

    @property
    def default_variant(self) -> Variant:
        """The variant a bare label runs."""
        return self.variants[0]

    def variant(self, name: str | None) -> Variant:
        """The variant by name (case-insensitive), the default one for None."""
        if name is None:
            return self.default_variant
        for v in self.variants:
            if v.name == name.lower():
                return v
        names = ", ".join(v.name for v in self.variants)
        raise ParameterError(f"{self.name} has no variant {name!r} (variants: {names})")

    def make(self, population: int = DEFAULT_POPULATION, variant: str | None = None,
             **params: Any) -> Optimizer:
        """An instance with the variant's parameters, overridden by ``params``."""
        return self.cls(population, **{**self.variant(variant).params, **params})


_REGISTRY: dict[str, Algorithm] = {}
_entry_points_loaded = False


def register(spec: Algorithm | type[Optimizer], *, replace: bool = False) -> Algorithm:
    """Add an algorithm (a spec, or an Optimizer subclass under its ``name``); returns its spec."""
    if isinstance(spec, type) and issubclass(spec, Optimizer):
        spec = Algorithm(spec.name, spec, (spec.__doc__ or spec.name).strip().splitlines()[0])
    if not isinstance(spec, Algorithm):
        raise TypeError(f"register() takes an Algorithm or an Optimizer subclass, got {spec!r}")
    key = spec.name.lower()
    if not key.isidentifier() or key != spec.name:
        raise ValueError(f"algorithm name {spec.name!r} must be a lower-case identifier")
    if key in _REGISTRY and not replace and _REGISTRY[key] is not spec:
        raise ValueError(f"algorithm {key!r} is registered already")
    _REGISTRY[key] = spec
    return spec


def unregister(name: str) -> None:
    """Remove an algorithm (for tests and notebooks that register throwaway ones)."""
    _REGISTRY.pop(name.lower(), None)


def _load_entry_points() -> None:
    """Register what installed packages declare under ENTRY_POINT_GROUP, once per process."""
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        register(ep.load(), replace=True)


def algorithms() -> Mapping[str, Algorithm]:
    """Every registered algorithm by name, in registration order (read-only view)."""
    _load_entry_points()
    return MappingProxyType(_REGISTRY)


def names() -> list[str]:
    """The registered algorithm names."""
    return list(algorithms())


def get(name: str) -> Algorithm:
    """The algorithm registered under ``name`` (case-insensitive)."""
    table = algorithms()
    spec = table.get(str(name).lower())
    if spec is None:
        raise ParameterError(f"unknown algorithm {name!r}; choose from {', '.join(table)}")
    return spec


def labels() -> Iterator[str]:
    """Every runnable label: ``ALGO`` for the default variant, ``ALGO:VARIANT`` for the others."""
    for spec in algorithms().values():
        yield spec.name
        for v in spec.variants[1:]:
            yield f"{spec.name}:{v.name}"


@dataclass(frozen=True)
class Method:
    """A parsed label: the algorithm and its variant."""

    algorithm: Algorithm
    variant: Variant

    @property
    def label(self) -> str:
        """The canonical label (lower case; the default variant unnamed)."""
        if self.variant is self.algorithm.default_variant:
            return self.algorithm.name
        return f"{self.algorithm.name}:{self.variant.name}"


def parse_label(label: str) -> Method:
    """``ALGO`` or ``ALGO:VARIANT`` → the registered algorithm and variant (ParameterError)."""
    name, colon, variant = str(label).strip().partition(":")
    spec = get(name)
    if colon and not variant:
        raise ParameterError(f"{label!r}: empty variant after ':'")
    return Method(spec, spec.variant(variant if colon else None))


def make_optimizer(name: str, population: int = DEFAULT_POPULATION, **params: Any) -> Optimizer:
    """The optimizer registered under ``name`` (a label; case-insensitive), validated."""
    method = parse_label(name)
    return method.algorithm.make(population, method.variant.name, **params)


def markdown_table() -> str:
    """The registered algorithms, variants and parameters as Markdown (docs/algorithms.md)."""
    lines = ["| label | what | parameters over the class defaults | field |", "|---|---|---|---|"]
    for spec in algorithms().values():
        for v in spec.variants:
            label = spec.name if v is spec.default_variant else f"{spec.name}:{v.name}"
            what = spec.doc if v is spec.default_variant else (v.doc or v.name)
            params = ", ".join(f"`{k}={val!r}`" for k, val in v.params.items()) or "–"
            lines.append(f"| `{label}` | {what} | {params} | {v.guidance} |")
    return "\n".join(lines) + "\n"


register(Algorithm("ba", BA, "the standard bat algorithm (Yang 2010; Eqs. 8–13)"))
register(Algorithm("deba", DEBA, "BA whose local search is DE mutation and crossover"
                                 " (Wang et al. 2016)"))
register(Algorithm("cpfiba", CPFIBA, "BA + potential field + success-rate inertia + chaos"
                                     " (the paper's Algorithm 1); by default our field, the"
                                     " chaos off and the inertia constant",
                   (Variant("improved", IMPROVED_VARIANT, "jacobi",
                            "band field on every candidate (our settings); chaos and the"
                            " success-rate inertia off: bench/ablation.py finds they add"
                            " nothing"),
                    Variant("paper", PAPER_VARIANT, "paper",
                            "the paper's Algorithm 1 and field as printed"))))
