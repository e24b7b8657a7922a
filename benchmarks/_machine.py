"""Machine description for benchmark result files (CPU model, cores, versions)."""

from __future__ import annotations

import os
import platform


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine_line() -> str:
    """One line: CPU model, logical cores, Python and key package versions."""
    import gymnasium
    import mujoco
    import numpy

    return (f"{cpu_model()}, {os.cpu_count()} logical cores, Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, mujoco {mujoco.__version__}, "
            f"gymnasium {gymnasium.__version__}")
