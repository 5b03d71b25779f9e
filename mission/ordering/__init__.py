"""POI ordering (paper Section III-A and better): which POI to visit when.

``order_pois(scenario)`` is the stage's entry point; ``solve_closed`` (the memetic default) and
``solve_paper_ga`` (Algorithm 1) work on any distance matrix, e.g. a TSPLIB instance.

The names are imported from their modules when first used (PEP 562): a process that needs only
the solver (``mission.ordering.kernelhost``'s) does not import ``order`` and with it the
geodesics and scipy (~0.5 s).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mission.ordering.memetic import MemeticConfig, solve_closed
    from mission.ordering.order import METRICS, SOLVERS, OrderResult, order_pois, resolve_metric
    from mission.ordering.paper_ga import PaperGaConfig, repair_path, solve_paper_ga
    from mission.ordering.tour import OrderingError, path_length, route_cost, tour_length

_FROM = {"MemeticConfig": "memetic", "solve_closed": "memetic",
         "METRICS": "order", "SOLVERS": "order", "OrderResult": "order", "order_pois": "order",
         "resolve_metric": "order",
         "PaperGaConfig": "paper_ga", "repair_path": "paper_ga", "solve_paper_ga": "paper_ga",
         "OrderingError": "tour", "path_length": "tour", "route_cost": "tour",
         "tour_length": "tour"}

__all__ = ["METRICS", "SOLVERS", "MemeticConfig", "OrderResult", "OrderingError",
           "PaperGaConfig", "order_pois", "path_length", "repair_path", "resolve_metric",
           "route_cost", "solve_closed", "solve_paper_ga", "tour_length"]


def __getattr__(name: str) -> Any:
    module = _FROM.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
