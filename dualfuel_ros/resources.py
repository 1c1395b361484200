"""Where the package's shipped files (config/) live.

The ament share directory after a colcon install, or the source tree in a development (pip -e)
install.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = "dualfuel_ros"


def share_dir() -> Path:
    """share/dualfuel_ros of an ament install, else the repository root."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory(PACKAGE))
        except (PackageNotFoundError, LookupError, ValueError, OSError):
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parents[1]


def config_path(*parts: str) -> Path:
    """Path of a file under config/, e.g. ``config_path("params", "model_paper.yaml")``."""
    return share_dir().joinpath("config", *parts)
