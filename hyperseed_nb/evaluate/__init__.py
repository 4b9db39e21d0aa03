"""Evaluation: placement metrics and the comparison report. Reads results; the lines
it measures come from the pipeline."""

from . import metrics, report

__all__ = ["metrics", "report"]
