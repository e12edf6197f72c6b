"""The report's sections (stage ``report``, :mod:`pipeline.stages.report` assembles them into ``REPORT.md``).

:mod:`~pipeline.reporting.sections.paper`: the paper's two plants (the comparison table, statistics, references,
clips, figures, control analysis); :mod:`~pipeline.reporting.sections.configured`: every configured experiment
(Gymnasium's score beside the published results, the control analysis, the clips), one row or clip per
experiment of ``metrics/models.json``, so that a new plant appears without an edit here;
:mod:`~pipeline.reporting.sections.studies`: the committed studies. Every sentence is computed from a metrics
file; nothing is typed in but the paper's and the published numbers, quoted as such.
"""

from __future__ import annotations


def fmt(x, digits=1) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, (int,)) and not isinstance(x, bool):
        return str(x)
    return f"{x:.{digits}f}"

