"""``python -m benchmarks.evaluate_cmd [evaluate options] [--resume]``.

The CLI's ``evaluate`` subcommand with ``--resume`` (:func:`benchmarks.evaluate.main`), as a
module of its own: ``python -m benchmarks.evaluate`` would run a module that the package's
``__init__`` has already imported (runpy warns about that).
"""

from __future__ import annotations

import sys

from benchmarks.evaluate import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
