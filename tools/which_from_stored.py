"""Report the which table from the cells stored so far, running none (a grid stopped before its end)."""

import sys
from pathlib import Path

from tuners.experiments.which import EXPERIMENT
from tuners.harness import experiment as driver
from tuners.harness.experiment import Finished
from tuners.harness.store import open_store

args, plan = driver.parse(EXPERIMENT, sys.argv[1:])
cells = list(EXPERIMENT.cells(args, plan))
store, _ = open_store(Path(args.out) / EXPERIMENT.store_name, resume=True, fresh=False)
try:
    rows = {r.key: r for r in store.rows()}
finally:
    store.close()
print(f"{sum(c.key in rows for c in cells)} of {len(cells)} cells stored")
EXPERIMENT.report(args, plan, cells, Finished(rows, None, 0.0, Path(args.out)))
