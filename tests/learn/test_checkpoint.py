"""Checkpoints are data: loading one never runs code, and one missing what a predictor
reads is refused with one line."""

import pytest
import torch

from cfplan.errors import StoreError
from cfplan.learn.checkpoint import read_checkpoint
from cfplan.learn.models import load_model
from tests.conftest import ROOT


class _RunsCodeOnLoad:
    """Pickled as a call of open(marker, 'w'): unpickling it would create the marker."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_a_checkpoint_that_would_run_code_is_refused_and_the_code_never_runs(tmp_path):
    marker = tmp_path / "ran"
    bad = tmp_path / "model.pt"
    torch.save({"kind": "cfplan.model", "schema_version": 1, "x": _RunsCodeOnLoad(marker)}, bad)
    assert not marker.exists()
    with pytest.raises(StoreError, match="could run code"):
        load_model(bad)
    assert not marker.exists()


@pytest.mark.parametrize(
    ("state", "phrase"),
    [
        ({"kind": "cfplan.model", "schema_version": 1}, "'config'"),
        ({"kind": "cfplan.model", "schema_version": 1, "config": ""}, "'model' weights"),
        ({"kind": "other"}, "not a cfplan model"),
    ],
)
def test_a_checkpoint_without_what_a_predictor_reads_is_refused(tmp_path, state, phrase):
    path = tmp_path / "m.pt"
    torch.save(state, path)
    with pytest.raises(StoreError, match=phrase):
        read_checkpoint(path)


def test_the_shipped_checkpoint_loads_as_plain_data():
    state = read_checkpoint(ROOT / "models" / "cfplan_mixed.pt")
    assert state["kind"] == "cfplan.model" and len(state["normaliser"]["mean"]) == 36
