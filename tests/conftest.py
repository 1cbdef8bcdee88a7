"""Suite-wide set-up: compile the kernel's loops once, in parallel, before the workers.

Each compensator kind has its own generated, disk-cached loop (dualaxis.simulation.kernel
.build), and a fresh machine compiles each in 20-60 s. With the suite on several
pytest-xdist workers, every worker that meets a kind would compile it itself; compiling
the kinds the suite uses once, one process per kind, before the workers start, leaves
the workers only cache loads. Nothing here changes a result: a kind that was not warmed
is compiled on first use, as before.

Tests marked ``slow`` run first: pytest-xdist hands tests out in collection order, and a
30 s test collected last keeps one worker busy while the other idles.
"""

from __future__ import annotations

import os
import subprocess
import sys

#: The registered kinds the suite simulates through the compiled loop.
WARM_KINDS = ("none", "neural", "pid")

_WARM = """
import numpy as np
from dualaxis.compensators import make_compensator
from dualaxis.machine.platforms import get_platform
from dualaxis.references.scenarios import StepScenario
from dualaxis.simulation.kernel import metrics_compiled
from dualaxis.machine.system import DualAxisSystem

p = get_platform("paper-xy")
c = make_compensator({kind!r})
s = DualAxisSystem(p.plant_x, p.plant_y, 1e-3, p.controller(), p.controller(), c,
                   p.drive_x, p.drive_y, p.friction_x, p.friction_y)
x = np.zeros((1, s.n_params)); x[0, :6] = [1e3, 1e3, 1.0, 1e3, 1e3, 1.0]
metrics_compiled(s, x, StepScenario(15.0, 1e-3, 0.01))
"""


def pytest_collection_modifyitems(config, items) -> None:
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # stable


def pytest_configure(config) -> None:
    # Only in the process that starts the workers (or the only process): not in workers.
    if hasattr(config, "workerinput") or os.environ.get("DUALAXIS_NO_WARM"):
        return
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _WARM.format(kind=kind)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for kind in WARM_KINDS
    ]
    for proc in procs:
        proc.wait()


# ------------------------------------------------------------------ dask executor
import pytest  # noqa: E402


@pytest.fixture(scope="session")
def dask_cluster():
    """One small real ``LocalCluster`` (2 worker processes, 1 thread each) shared by the
    dask tests of a pytest process: its start costs ~3 s, its close ~1 s. Skipped, with
    the reason, when the ``dask`` extra is absent."""
    pytest.importorskip(
        "dask.distributed", reason="the dask extra is not installed: pip install 'dualaxis[dask]'"
    )
    import logging

    from dask.distributed import LocalCluster

    env = {"DUALAXIS_THREADS": "1", "NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
        env=env,
        # A task whose worker died is retried once, as on a LocalCluster the executor
        # starts (ExecutorSpec.retries); dask's default, 3, costs two more worker deaths.
        scheduler_kwargs={"allowed_failures": 1},
    )
    yield cluster
    cluster.close()
