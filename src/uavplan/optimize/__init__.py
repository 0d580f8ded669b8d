"""Generic population optimizers (BA, DEBA, CPFIBA) over vectorised box-bounded problems, and
the one registry that names them (:mod:`uavplan.optimize.registry`)."""

from __future__ import annotations

from uavplan.optimize.ba import BA
from uavplan.optimize.base import (
    DEFAULT_ITERATIONS,
    DEFAULT_POPULATION,
    Optimizer,
    OptimizeResult,
    Problem,
    Progress,
    Termination,
)
from uavplan.optimize.bounds import clip, reflect
from uavplan.optimize.chaos import logistic_map
from uavplan.optimize.cpfiba import CPFIBA
from uavplan.optimize.deba import DEBA
from uavplan.optimize.params import ParameterError
from uavplan.optimize.registry import (
    Algorithm,
    Variant,
    algorithms,
    get,
    labels,
    make_optimizer,
    parse_label,
    register,
    unregister,
)

__all__ = [
    "BA",
    "CPFIBA",
    "DEBA",
    "DEFAULT_ITERATIONS",
    "DEFAULT_POPULATION",
    "Algorithm",
    "OptimizeResult",
    "Optimizer",
    "ParameterError",
    "Problem",
    "Progress",
    "Termination",
    "Variant",
    "algorithms",
    "clip",
    "get",
    "labels",
    "logistic_map",
    "make_optimizer",
    "parse_label",
    "register",
    "reflect",
    "unregister",
]
