"""The benchmark suite: the paper's three tables over a matrix of sequences, modes and
front-ends, on Ray, with a cache and a report (``motslam suite``).

* :mod:`~motslam.suite.spec`: the YAML spec and the built-in default (:data:`DEFAULT_SPEC`);
* :mod:`~motslam.suite.plan`: the task graph (render, run, score, pool) and its cache keys;
* :mod:`~motslam.suite.cache`: one folder per key, made whole or not at all;
* :mod:`~motslam.suite.tasks`: what each task does (the same in a Ray worker and in-process);
* :mod:`~motslam.suite.actors`: the neural front-end's networks as Ray actors;
* :mod:`~motslam.suite.runner`: :func:`run_suite`, local Ray, a cluster, or serially;
* :mod:`~motslam.suite.report`, :mod:`~motslam.suite.figures`, :mod:`~motslam.suite.paper`:
  ``report.md`` / ``report.html``, the figures, and the paper's figures beside ours.

Ray is an optional dependency (``pip install motslam[suite]``); only the runner and the actors
import it.
"""

from motslam.suite.plan import Plan, Task, build_plan
from motslam.suite.runner import SuiteResult, run_suite
from motslam.suite.spec import DEFAULT_SPEC, Spec, load_spec, parse_spec

__all__ = [
    "DEFAULT_SPEC",
    "Plan",
    "Spec",
    "SuiteResult",
    "Task",
    "build_plan",
    "load_spec",
    "parse_spec",
    "run_suite",
]
