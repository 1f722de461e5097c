"""Optimisation programs built on drake_slide (ch. 4 and ch. 5 planners).

* :func:`plan_dynamic_regrasp` — the 15-variable dynamic regrasp program (Sec. 4.5);
* :func:`iterate_regrasp` with :class:`AnalyticExecutor` — iterative planning and
  execution (Sec. 4.7.2);
* :mod:`planning.spring.fcmap`, :mod:`planning.spring.regrasp`, :mod:`planning.spring.identify` —
  the spring-sliding FCmap, robust path program and parameter identification (ch. 5).
"""

from planning.pinch.arm3r import Arm3R
from planning.pinch.executor import ExecutionResult, RegraspExecutor
from planning.pinch.iterate import AnalyticExecutor, AnalyticExecutorConfig, iterate_regrasp
from planning.pinch.plan import DynamicRegraspPlan, load_plan
from planning.pinch.regrasp_program import PlannerConfig, plan_dynamic_regrasp

__all__ = [
    "AnalyticExecutor",
    "AnalyticExecutorConfig",
    "Arm3R",
    "DynamicRegraspPlan",
    "ExecutionResult",
    "PlannerConfig",
    "RegraspExecutor",
    "iterate_regrasp",
    "load_plan",
    "plan_dynamic_regrasp",
]
