"""The package version (read by hatch: pyproject.toml [tool.hatch.version])."""

__version__ = "0.1.0"
