"""The package version, written once: ``granmc.__version__``, ``granmc
--version`` and the distribution's metadata (pyproject.toml reads it here)."""
__version__ = "0.2.0.dev0"
