"""Which code made an output (the package version, and the git commit in a checkout) and
whether this code reads the config stored in it. No h5py here: plan --depth records its
version and reads the portable model's config without touching any HDF5 file."""

from __future__ import annotations

import subprocess
from pathlib import Path

import cfplan
from cfplan.config import Config, config_from_yaml
from cfplan.errors import ConfigError, StoreError


def code_version() -> str:
    """Package version plus the git commit when run from a checkout."""
    root = Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        sha = ""
    return f"{cfplan.__version__}+{sha}" if sha else cfplan.__version__


def stored_config(text: str, path: str | Path) -> Config:
    """The config stored in an output file; a StoreError naming the fix if this cfplan
    cannot read it (the file was made by another version)."""
    try:
        return config_from_yaml(text)
    except ConfigError as exc:
        raise StoreError(
            f"{path} was made by another cfplan version ({exc}); regenerate it with this one"
        ) from None
