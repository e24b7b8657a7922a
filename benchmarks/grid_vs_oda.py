"""Q-ODA against grid Q-learning, SVQ, SOM and the map-aware planners, on every scenario.

    python benchmarks/grid_vs_oda.py [--scenarios a,b] [--seeds 10] [--episodes 400]
        [--methods grid_K49,grid_K121,grid_K400,svq,som,oda,astar,oracle]
        [--reward-variants] [--backend process|ray|serial] [--workers N]
        [--out benchmarks/results/grid_vs_oda]

A thin wrapper: this is ``camp benchmark`` (``camp_mujoco/experiments/benchmark.py``, where
the specs, the aggregation, the tables and the figures live) with ``--out`` defaulting to
``benchmarks/results/grid_vs_oda``. ``--help`` documents every option.
"""

from __future__ import annotations

import sys
from pathlib import Path

from camp_mujoco.cli.benchmark import main

DEFAULT_OUT = Path(__file__).resolve().parent / "results" / "grid_vs_oda"

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:], prog="python benchmarks/grid_vs_oda.py",
                  default_out=str(DEFAULT_OUT)))
