"""The analysis vocabulary: the labels of the dimensions every layer shares (method.md sections 4-6).

The two definitions of the rearranging particles, the tie rules of the optimal horizon T_opt
and the league-table scores. They name the ``definition``, ``tie_rule`` and ``metric``
dimensions of ``analysis.nc`` and ``league.nc`` and the rows of the report CSVs; this bottom-layer
module is their one source (imported by io, pipeline and report alike).
"""

#: how T_opt breaks ties between horizons of equal rank (``analysis.t_opt_ties``; dimension ``tie_rule``)
TIE_RULES = ("first", "last", "mean", "median")

#: the two definitions of the rearranging particles (dimension ``definition``)
DEFINITIONS = ("critical_mode", "d2min")

#: the league-table scores (dimension ``metric``; :mod:`jampy.pipeline.scores`)
METRICS = (*(f"rank_{k}_{d}" for d in DEFINITIONS for k in ("top1", "topk")), "auc", "precision")
