"""POI ordering (paper Section III-A and better): which POI to visit when.

``order_pois(scenario)`` is the stage's entry point; ``solve_closed`` (the memetic default) and
``solve_paper_ga`` (Algorithm 1) work on any distance matrix, e.g. a TSPLIB instance.
"""

from mission.ordering.memetic import MemeticConfig, solve_closed
from mission.ordering.order import METRICS, SOLVERS, OrderResult, order_pois, resolve_metric
from mission.ordering.paper_ga import PaperGaConfig, repair_path, solve_paper_ga
from mission.ordering.tour import OrderingError, path_length, route_cost, tour_length

__all__ = ["METRICS", "SOLVERS", "MemeticConfig", "OrderResult", "OrderingError",
           "PaperGaConfig", "order_pois", "path_length", "repair_path", "resolve_metric",
           "route_cost", "solve_closed", "solve_paper_ga", "tour_length"]
