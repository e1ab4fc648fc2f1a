"""Experiments: the dissertation's chapter 4 as runnable functions (and the CLI behind them).

- :func:`make_task`, :class:`TaskSpec`: the three tasks by name, and a small
  picklable stand-in that builds its task once per worker process.
- :func:`learn`: repeated policy-search runs with trial logs and a summary.
- :func:`brute_force_optimum`: the objective surface and its de-biased optimum.
- :mod:`~activetouch.experiments.plots`: the figures of chapter 4.
- :func:`run_demo`: the main job of ``make demo``.
- :mod:`~activetouch.experiments.collection` and :mod:`~activetouch.experiments.online`:
  ``activetouch collect`` and ``learn --online``, sessions on a rig.
- :mod:`~activetouch.experiments.reporting`: the files and tables a finished
  ``learn`` or ``surface`` leaves.
- :mod:`~activetouch.experiments.study`: the optimiser comparison of appendix A
  (``activetouch benchmark``): tables, Markdown, plots and CSV.

This layer sits above :mod:`activetouch.tasks` and :mod:`activetouch.search`,
beside :mod:`activetouch.cli`, which only parses arguments and calls it.
"""

from activetouch.experiments.brute_force import BruteForce, brute_force_optimum
from activetouch.experiments.learning import LearnSummary, RunResult, learn
from activetouch.experiments.task_spec import TASKS, TaskSpec, make_task

__all__ = [
    "TASKS",
    "BruteForce",
    "LearnSummary",
    "RunResult",
    "TaskSpec",
    "brute_force_optimum",
    "learn",
    "make_task",
]
