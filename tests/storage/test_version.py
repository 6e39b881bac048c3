"""Which code made an output, and whether this code reads the config stored in it."""

import subprocess
from pathlib import Path

import pytest

import cfplan
from cfplan.config import config_to_yaml, load_config
from cfplan.errors import StoreError
from cfplan.storage.version import code_version, stored_config

ROOT = Path(__file__).resolve().parents[2]


def test_the_version_names_the_commit_in_a_checkout():
    version = code_version()
    assert version.startswith(cfplan.__version__)
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    )
    if head.returncode == 0:  # a checkout (CI's clean clone is one)
        assert version == f"{cfplan.__version__}+{head.stdout.strip()}"


def test_a_stored_config_reads_back_and_a_foreign_one_names_the_fix():
    cfg = load_config()
    assert stored_config(config_to_yaml(cfg), "x.h5") == cfg
    foreign = config_to_yaml(cfg).replace("guide: auto", "guide: off")
    with pytest.raises(StoreError, match="x.h5 was made by another cfplan version.*regenerate"):
        stored_config(foreign, "x.h5")
