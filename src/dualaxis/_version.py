"""The installed version of dualaxis, without importing the package namespace (a module
inside the package that imports ``dualaxis`` itself would make an import cycle)."""

from __future__ import annotations

__all__ = ["package_version"]


def package_version() -> str:
    """The installed version of dualaxis (``0.0.0`` in an uninstalled source tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("dualaxis")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0.0.0"
