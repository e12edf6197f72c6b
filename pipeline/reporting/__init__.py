"""What the results come to: measures, statistics, figures, and the report's sections.

:mod:`~pipeline.reporting.metrics` (the outcomes of learning runs, defined once),
:mod:`~pipeline.reporting.stats` (bootstrap intervals, Wilson, Mann-Whitney, curve bands),
:mod:`~pipeline.reporting.efficiency` (learning speed from a curve), :mod:`~pipeline.reporting.analysis`
(the cart-pole's control analysis: the learned filters as control structures, gathered and counted),
:mod:`~pipeline.reporting.figures` (every figure, drawn from arrays) and :mod:`pipeline.reporting.sections`
(the report's text, which stage ``report`` assembles).

Nothing is imported here: the experiments import :mod:`~pipeline.reporting.metrics` in every stage, so this
file is a dependency of nearly every stage in ``dvc.yaml``, and a change of one module reruns only the stages
that import it.
"""
