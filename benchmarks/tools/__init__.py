"""Tooling apart from the paper's benchmark: how fast, how lean, where the release lands.

* :mod:`benchmarks.tools.perf` -- ``palm-roll-bench perf``: physics and env step rates, the
  expert's predict time, the force solver, the evaluation grid's throughput;
* :mod:`benchmarks.tools.soak` -- ``palm-roll-bench soak``: a long run watching memory;
* :mod:`benchmarks.tools.landing` -- ``palm-roll-bench landing``: where the full expert's
  released object comes to rest on the palm.

The benchmark itself (grids, rows, reports, Fig. 7) never imports these.
"""

from __future__ import annotations

__all__: list[str] = []
